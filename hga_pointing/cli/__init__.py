"""Command-line tools (console scripts): campaign, reduce, bag, monitor."""

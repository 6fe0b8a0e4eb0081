"""The campaign summary a person reads, side by side with the memo's numbers.

Shared by the offline campaign and the node-graph campaign so that both
print the same table from the same JSON record.
"""

from __future__ import annotations

from typing import Any

from hga_pointing import constants as memo


def _memo(table: dict[Any, float], key: object) -> str:
    value = table.get(key)
    return "   -  " if value is None else f"{value:6.2f}"


def summary_lines(run: dict[str, Any]) -> list[str]:
    """Lines of the per-calibration table and the headline comparison."""
    cals = run["calibrations"]
    summary = run.get("summary", {})
    lines = [
        "cal  day  sol  pattern           used  3sig-ellipse   residual err (deg)   "
        "worst X (deg)    worst S (deg)   NEES",
        "                                       (arcmin)       ours   memo          "
        "ours   memo      ours   memo",
    ]
    prior = summary.get("a_priori")
    if prior:
        lines.append(
            f"a priori                               {prior['ellipse_3sigma_semimajor_arcmin']:7.1f}     "
            f"{prior['residual_calibration_error_deg']:6.2f} "
            f"{_memo(memo.MEMO_RESIDUAL_CALIBRATION_ERROR_DEG, 'a_priori')}"
            f"        {prior['worst_case_pointing_deg']['x']:6.2f} {_memo(memo.MEMO_WORST_CASE_X_DEG, 'a_priori')}"
            f"    {prior['worst_case_pointing_deg']['s']:6.2f} {_memo(memo.MEMO_WORST_CASE_S_DEG, 'a_priori')}"
        )
    for c in cals:
        n = c["number"]
        residual = c.get("residual_calibration_error_deg", float("nan"))
        worst = c.get("worst_case_pointing_deg", {"x": float("nan"), "s": float("nan")})
        lines.append(
            f"{n:3d} {c['day']:5.0f}  {c['solution'][:3]}  {c['pattern'][:16]:16s} {c['samples_used']:5d}  "
            f"{c['ellipse_3sigma_semimajor_arcmin']:7.1f}     "
            f"{residual:6.2f} {_memo(memo.MEMO_RESIDUAL_CALIBRATION_ERROR_DEG, n)}        "
            f"{worst['x']:6.2f} {_memo(memo.MEMO_WORST_CASE_X_DEG, n)}    "
            f"{worst['s']:6.2f} {_memo(memo.MEMO_WORST_CASE_S_DEG, n)}   {c['nees']:6.1f}"
        )
    enc = summary.get("encounters", {})
    memo_ell = memo.MEMO_ELLIPSE_3SIGMA_SEMIMAJOR_ARCMIN
    lines.append("")
    lines.append("3-sigma error-ellipse semi-major axis (arcmin)      ours    memo")
    if prior:
        lines.append(f"  a priori                                        "
                     f"{prior['ellipse_3sigma_semimajor_arcmin']:6.1f}  {memo_ell['a_priori']:6.1f}")
    for name in ("venus", "mercury"):
        if name in enc:
            e = enc[name]
            lines.append(f"  {name.capitalize():8s} encounter (day {e['day']:.0f}, from cal {e['from_calibration']:2d})"
                         f"       {e['ellipse_3sigma_semimajor_arcmin']:6.1f}  {memo_ell[name]:6.1f}")
    final = summary.get("final")
    if final and prior:
        lines.append(
            f"residual calibration error (deg): {prior['residual_calibration_error_deg']:.2f} -> "
            f"{final['residual_calibration_error_deg']:.2f} (memo 1.65 -> 0.07)")
        lines.append(
            f"worst-case X-band pointing (deg): {prior['worst_case_pointing_deg']['x']:.2f} -> "
            f"{final['worst_case_pointing_deg']['x']:.2f} (memo 2.41 -> 0.87)")
    return lines


def unmeasured_calibrations(calibrations: list[dict[str, Any]]) -> list[str]:
    """One line for each calibration of a run that used no samples: such a run is not a result.

    Its "estimate" is the prior carried forward, whatever the table printed
    for it; the line says why the samples went (the rejection reasons).
    """
    lines = []
    for c in calibrations:
        if int(c["samples_used"]) > 0:
            continue
        reasons = ", ".join(f"{reason} {count}" for reason, count in sorted(c.get("rejections", {}).items()))
        lines.append(f"calibration {c['number']}: used no samples ({int(c['samples_rejected'])} rejected"
                     + (f": {reasons})" if reasons else ")"))
    return lines

# shellcheck shell=bash
# The one environment entry point of the project.  Source it:
#     source scripts/env.sh
# or run a command through it:  scripts/with-env <command...>
#
# It puts the project's venv (which is the ament prefix of the ROS 2 PyPI
# wheels) and the colcon install/ space on the paths, and keeps DDS on this
# machine: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a Fast DDS profile
# that allows only the loopback interface and shared memory, unless the user
# has set either already.

_hga_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
export HGA_ROOT="${_hga_root}"
export HGA_VENV="${HGA_VENV:-${_hga_root}/.venv}"

if [ ! -x "${HGA_VENV}/bin/python" ]; then
  echo "scripts/env.sh: no venv at ${HGA_VENV}: run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi

export VIRTUAL_ENV="${HGA_VENV}"
case ":${PATH}:" in *":${HGA_VENV}/bin:"*) ;; *) export PATH="${HGA_VENV}/bin:${PATH}" ;; esac
case ":${AMENT_PREFIX_PATH:-}:" in *":${HGA_VENV}:"*) ;; *) export AMENT_PREFIX_PATH="${HGA_VENV}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}" ;; esac
case ":${CMAKE_PREFIX_PATH:-}:" in *":${HGA_VENV}:"*) ;; *) export CMAKE_PREFIX_PATH="${HGA_VENV}${CMAKE_PREFIX_PATH:+:${CMAKE_PREFIX_PATH}}" ;; esac

# DDS stays on loopback, always (unless the user chose otherwise).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-${_hga_root}/config/fastdds_loopback.xml}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PYTHONUNBUFFERED=1

if [ -f "${_hga_root}/install/setup.bash" ] && [ -n "${BASH_VERSION:-}" ]; then
  # colcon's setup warns that the venv prefix has no local_setup.*: harmless.
  # colcon's scripts read unset variables: relax nounset while sourcing.
  case $- in *u*) _hga_nounset=1; set +u ;; *) _hga_nounset= ;; esac
  # shellcheck disable=SC1091
  source "${_hga_root}/install/setup.bash"
  [ -n "${_hga_nounset}" ] && set -u
  unset _hga_nounset
fi
# The package's executables (ros2 run looks here too) on PATH, for hga-campaign & co.
case ":${PATH}:" in *":${_hga_root}/install/hga_pointing/lib/hga_pointing:"*) ;;
  *) export PATH="${_hga_root}/install/hga_pointing/lib/hga_pointing:${PATH}" ;; esac
unset _hga_root

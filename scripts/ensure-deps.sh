#!/usr/bin/env bash
# Installs the system packages hexsculpt builds against (Debian/Ubuntu), if they are missing:
# CGAL 5.5 headers (libcgal-dev, which brings GMP, MPFR and Boost), Eigen (for CGAL's oriented
# bounding box), netCDF (libnetcdf-dev, for Exodus II output), pkg-config and a C++ compiler. Safe to run again: it only installs what is absent.
set -euo pipefail
need=()
[ -f /usr/include/CGAL/version.h ] || need+=(libcgal-dev)
[ -f /usr/include/eigen3/Eigen/Dense ] || need+=(libeigen3-dev)
[ -f /usr/include/netcdf.h ] || need+=(libnetcdf-dev)
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
command -v g++ >/dev/null 2>&1 || need+=(g++)
if [ ${#need[@]} -gt 0 ]; then
  echo "installing ${need[*]}" >&2
  SUDO=""
  if [ "$(id -u)" != 0 ]; then
    command -v sudo >/dev/null 2>&1 || { echo "error: run as root, or install: ${need[*]}" >&2; exit 1; }
    SUDO=sudo
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi
command -v cargo >/dev/null 2>&1 || { echo "error: cargo not found; install a Rust toolchain (rustup) first" >&2; exit 1; }

#!/usr/bin/env bash
# Installs exactly what the build needs on Debian 12, and does nothing when it is all there.
set -euo pipefail
packages=(cmake g++ make pkg-config python3
          libembree-dev libtbb-dev libopenexr-dev libopenvdb-dev libboost-iostreams-dev
          libtinygltf-dev libgtest-dev libpng-dev libjpeg62-turbo-dev gnuplot-nox)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Optional: Slurm and munge for stages_cli.slurm (mg-slurm on a private single-node cluster);
# without them that test is skipped, so a failed install only says so.
optional=()
for p in slurm-wlm munge; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || optional+=("$p")
done
if [ ${#missing[@]} -eq 0 ] && [ ${#optional[@]} -eq 0 ]; then
  exit 0
fi
echo "setup: installing ${missing[*]} ${optional[*]}" >&2
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
$SUDO apt-get update -qq
if [ ${#missing[@]} -gt 0 ]; then
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [ ${#optional[@]} -gt 0 ]; then
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${optional[@]}" >/dev/null ||
    echo "setup: ${optional[*]} not installed: stages_cli.slurm will be skipped" >&2
fi

#!/usr/bin/env bash
# Make sure the system libraries Qt's xcb platform and Xvfb need are present.
# On Debian as root, installs the missing ones with apt-get; otherwise prints
# the exact command to run and stops.
set -euo pipefail

packages=(xvfb xauth libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-image0
          libxcb-render-util0 libxcb-xinerama0 libxcb-xkb1 libxkbcommon-x11-0
          libgl1 libegl1)

missing=()
if command -v dpkg-query >/dev/null 2>&1; then
    for p in "${packages[@]}"; do
        if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
            missing+=("$p")
        fi
    done
else
    command -v Xvfb >/dev/null 2>&1 || missing+=(xvfb)
fi

[ ${#missing[@]} -eq 0 ] && exit 0

line="apt-get install -y ${missing[*]}"
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "musclebench: installing system packages for Qt and Xvfb: ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
    echo "musclebench: Qt's xcb platform and Xvfb need system packages that are missing." >&2
    echo "Run as root:  apt-get update && $line" >&2
    exit 1
fi

#!/usr/bin/env bash
# Installs the system libraries the headless renderer needs (EGL + Mesa's software rasteriser).
set -euo pipefail

have_libs() {
    ldconfig -p | grep -q 'libEGL.so.1' && ldconfig -p | grep -q 'libEGL_mesa.so.0' \
        && compgen -G '/usr/lib/*/dri/swrast_dri.so' > /dev/null
}

if have_libs; then
    exit 0
fi

packages="libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
if command -v apt-get > /dev/null && [ "$(id -u)" = 0 ]; then
    echo "installing renderer libraries: $packages"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $packages > /dev/null
elif command -v apt-get > /dev/null && command -v sudo > /dev/null; then
    sudo apt-get update -qq
    sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $packages
else
    echo "error: the renderer needs EGL and Mesa (Debian: apt-get install $packages;" \
         "Fedora: dnf install mesa-libEGL mesa-dri-drivers); install them and rerun make" >&2
    exit 1
fi

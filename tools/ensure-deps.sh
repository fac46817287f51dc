#!/usr/bin/env bash
# ensure-deps.sh GROUP... — makes sure the Debian packages a make target needs
# are installed, installing the missing ones with apt-get when run as root.
# Prints what it checks and what it does; silent apart from one line when
# everything is already there, so a second run costs a few dpkg queries.
#
# Groups:
#   build  C compiler and make (firmware, SIL library)
#   venv   python3 with the venv module (the Python venv is made by make)
#   test   cmocka (C unit tests), clang with its sanitizer and libFuzzer
#          runtime (the second compiler; make fuzz), the Cortex-M cross
#          compiler (make mcu), QEMU for the Cortex-M7 board
#          (qemu-system-arm: mps2-an500), and
#          what the SocketCAN test needs to boot a VM with vcan: qemu, a
#          Debian kernel, busybox-static, iproute2, kmod; can-utils (candump,
#          cangen on vcan0 in that test)
set -euo pipefail

packages_for() {
    case "$1" in
        build) echo "gcc make libc6-dev" ;;
        venv) echo "python3 python3-venv" ;;
        test) echo "libcmocka-dev clang-14 libclang-rt-14-dev gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm qemu-system-x86 linux-image-amd64 busybox-static iproute2 kmod can-utils" ;;
        *) echo "ensure-deps: unknown group '$1' (allowed: build, venv, test)" >&2; exit 2 ;;
    esac
}

installed() {
    # A package counts as present if dpkg says so, or (for packages whose
    # only job is to provide a file) if that file is there.
    case "$1" in
        python3) command -v python3 >/dev/null 2>&1 && return 0 ;;
        python3-venv) python3 -c 'import ensurepip, venv' >/dev/null 2>&1 && return 0 ;;
        linux-image-amd64) compgen -G '/boot/vmlinuz-*' >/dev/null && return 0 ;;
        gcc) command -v gcc >/dev/null 2>&1 && return 0 ;;
        make) command -v make >/dev/null 2>&1 && return 0 ;;
    esac
    command -v dpkg-query >/dev/null 2>&1 || return 1
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'
}

missing=()
for group in "$@"; do
    for pkg in $(packages_for "$group"); do
        installed "$pkg" || missing+=("$pkg")
    done
done

if [ ${#missing[@]} -eq 0 ]; then
    echo "ensure-deps: Debian packages for '$*' present"
    exit 0
fi

echo "ensure-deps: missing Debian packages for '$*': ${missing[*]}"
if [ "$(id -u)" != "0" ]; then
    echo "ensure-deps: not root; install them with:" >&2
    echo "  sudo apt-get install -y --no-install-recommends ${missing[*]}" >&2
    exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "ensure-deps: apt-get not found; install ${missing[*]} by hand" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
echo "ensure-deps: running apt-get update"
apt-get update -qq
echo "ensure-deps: running apt-get install -y --no-install-recommends ${missing[*]}"
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "ensure-deps: installed ${missing[*]}"

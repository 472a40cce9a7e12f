#!/usr/bin/env bash
# The on-chip toolchain (issue 14) from Debian packages: the Cortex-M4F cross compiler, newlib
# (semihosting) and QEMU's STM32F405 board. apt-get runs only when a tool is missing; needs root.
set -euo pipefail
missing=()
command -v arm-none-eabi-gcc >/dev/null || missing+=(gcc-arm-none-eabi)
# newlib's semihosting library for the target's multilib (gcc prints the bare name if it has none)
rdimon=$(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -print-file-name=librdimon.a 2>/dev/null || true)
[ -f "$rdimon" ] || missing+=(libnewlib-arm-none-eabi)
command -v qemu-system-arm >/dev/null || missing+=(qemu-system-arm)
command -v cc >/dev/null || missing+=(gcc)
if [ ${#missing[@]} -eq 0 ]; then
    echo "install_toolchain: cc, arm-none-eabi-gcc, newlib and qemu-system-arm present"
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "install_toolchain: missing ${missing[*]}: run as root (or: sudo apt-get install -y ${missing[*]})" >&2
    exit 1
fi
echo "install_toolchain: installing ${missing[*]}"
apt-get update -q
DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"

#!/usr/bin/env bash
# mcu-report.sh DIR — prints code size and static RAM of the Cortex-M7 build
# of the navigation core (objects in DIR/core, image DIR/rins-core-m7.elf,
# holding the application's rins_ins_t), the code size of the app objects
# compiled for it (DIR/app, DIR/gen: not linked into the image yet) and the
# size of the app's state fw_app_t (DIR/probe/app_state.o), and fails if
#   - a core or app object has .data or .bss (no mutable globals), or
#   - the linked image pulls in newlib's stdio (printf and friends).
#   - the linked image pulls in one of newlib's transcendental functions
#     (the core has its own, rins_libm.h, so that it computes the same bits
#     as the x86-64 builds).
set -euo pipefail
dir=$1
size=arm-none-eabi-size
fail=0

# Prints a table of the objects' sizes and NAME_text_bytes=total; flags mutable static data.
objects() {
    local name=$1 total=0 o text data bss
    shift
    printf '%-28s %8s %8s %8s\n' object text data bss
    for o in "$@"; do
        read -r text data bss _ < <($size "$o" | awk 'NR==2 {print $1, $2, $3}')
        printf '%-28s %8d %8d %8d\n' "$(basename "$o")" "$text" "$data" "$bss"
        total=$((total + text))
        if [ "$data" != 0 ] || [ "$bss" != 0 ]; then
            echo "mcu: FAIL: $(basename "$o") has mutable static data (data=$data bss=$bss)" >&2
            fail=1
        fi
    done
    echo "${name}_text_bytes=$total"
}

echo "mcu: Cortex-M7 (fpv5-d16, hard float, -Os) build of the navigation core"
objects mcu_core "$dir"/core/*.o
read -r text data bss _ < <($size "$dir/rins-core-m7.elf" | awk 'NR==2 {print $1, $2, $3}')
echo "mcu_image_text_bytes=$text (core + libm + startup)"
ins_bytes=$((16#$(arm-none-eabi-nm -S "$dir/rins-core-m7.elf" | awk '$4 == "navigation" {print $2}')))
echo "mcu_image_static_ram_bytes=$((data + bss)) (data=$data bss=$bss: the application's rins_ins_t is $ins_bytes, the rest newlib's libm errno/reent)"
echo "mcu_ins_state_bytes=$ins_bytes (rins_ins_t: start-up, coarse alignment, Kalman filter, navigation)"
if arm-none-eabi-nm "$dir/rins-core-m7.elf" | grep -E ' (T|t) _?(printf|fprintf|vfprintf|_vfprintf_r|puts|fwrite|_svfprintf_r|iprintf)$'; then
    echo "mcu: FAIL: newlib stdio is linked in" >&2
    fail=1
else
    echo "mcu: no newlib stdio in the image"
fi
transcendental='sinf?|cosf?|tanf?|asinf?|acosf?|atanf?|atan2f?|expf?|exp2f?|expm1f?|logf?|log2f?|log10f?|log1pf?|powf?|sinhf?|coshf?|tanhf?|sincosf?|__ieee754_[a-z0-9_]*|__kernel_[a-z_]*'
if arm-none-eabi-nm "$dir/rins-core-m7.elf" | grep -E " (T|t|W) ($transcendental)$" | grep -v __ieee754_sqrt; then
    echo "mcu: FAIL: newlib's transcendental functions are linked in (the core must use rins_libm.h)" >&2
    fail=1
else
    echo "mcu: no newlib transcendental function in the image (sin, cos, atan2, asin are the core's own)"
fi
echo "mcu: the portable app (and its generated DBC code) compiled for the Cortex-M7, not linked yet"
objects mcu_app "$dir"/app/*.o "$dir"/gen/*.o
app_bytes=$((16#$(arm-none-eabi-nm -S "$dir/probe/app_state.o" | awk '$4 == "fw_app_state_size_probe" {print $2}')))
echo "mcu_app_state_bytes=$app_bytes (fw_app_t, the application's static RAM: configuration, the rins_ins_t of $ins_bytes, rotation, counters)"
exit $fail

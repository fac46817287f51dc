/*
 * mcu_app_state.c — not firmware: an object for the Cortex-M7 whose one
 * symbol is as large as the application's state (fw_app_t: configuration,
 * INS, rotation, counters), so that tools/mcu-report.sh can read the size the
 * target's ABI gives it (arm-none-eabi-nm -S) while the app is not linked
 * into an image yet.
 */
#include "fw_app.h"

const unsigned char fw_app_state_size_probe[sizeof(fw_app_t)] = {0u};

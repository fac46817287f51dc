/*
 * fuzz_config.c — the configuration parser on arbitrary text: the file
 * reader (platform/linux/config_file.c) on a memory buffer, each line
 * through fw_config_parse_line(), then the application's init on what was
 * accepted.
 *
 * Contracts: reading ends (bounded by the text's size) with 0 or -1 and a
 * message that names the source; a line the reader hands on is one line
 * (never a piece of one); init either accepts the configuration (then every
 * telemetry period is defined and the first steps run with a finite
 * solution) or says which field is wrong.
 */
#define _POSIX_C_SOURCE 200809L

#include "fuzz_support.h"

#include "config_file.h"
#include "fw_app.h"

static fw_app_t app_storage;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fw_config_t cfg;
    char error[512];
    FILE *file;
    int rc;
    if (size == 0u || size > 65536u) {
        return 0;
    }
    fw_config_default(&cfg);
    error[0] = '\0';
    file = fmemopen((void *)(uintptr_t)data, size, "r");
    FUZZ_CONTRACT(file != NULL);
    rc = fw_config_load_stream(&cfg, file, "fuzz.conf", error, sizeof error);
    (void)fclose(file);
    FUZZ_CONTRACT(rc == 0 || rc == -1);
    if (rc != 0) {
        FUZZ_CONTRACT(strncmp(error, "fuzz.conf:", 10u) == 0 && strlen(error) > 10u);
        return 0;
    }
    error[0] = '\0';
    if (fw_app_init(&app_storage, &cfg, error, sizeof error) != 0) {
        FUZZ_CONTRACT(strlen(error) > 0u && strchr(error, ':') != NULL);
        return 0;
    }
    {
        fw_outbox_t out;
        rins_imu_sample_t sample;
        rins_solution_t sol;
        int k;
        memset(&out, 0, sizeof out);
        memset(&sample, 0, sizeof sample);
        sample.encoder_angle_rad = (double)NAN;
        for (k = 0; k < 3; ++k) {
            (void)rins_ins_step(&app_storage.ins, &sample);
        }
        rins_ins_get_solution(&app_storage.ins, &sol);
        FUZZ_CONTRACT(isfinite(sol.latitude_rad) && isfinite(sol.velocity_enu_mps[0]) && isfinite(sol.q_b_n[0]));
        fw_app_hello(&app_storage, &out);
        FUZZ_CONTRACT(out.n_frames == 2u);
    }
    return 0;
}

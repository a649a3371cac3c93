/* samples/c/generate.c -- prompt -> physics-corrected two-person clip -> BVH files.
 *
 *   generate [-m MODEL_DIR] [-o OUT_PREFIX] [-s SECONDS] [--seed N] [--no-physics] "PROMPT"
 *
 * Writes OUT_PREFIX_0.bvh, OUT_PREFIX_1.bvh, ... (default prefix "generated") and prints the
 * generation report (JSON). The model bundle: -m, else $PHYSIINTER_MODEL, else models/default;
 * the ONNX Runtime library: $PHYSIINTER_ORT_LIB, else .ort/libonnxruntime.so.
 * Build: cc -std=c11 -Iinclude samples/c/generate.c -Ltarget/release -lphysiinter -o generate */
#include "physiinter.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Print the failing call's status and the library's message; return 1. */
static int fail(const char *what, physiinter_status st) {
    char msg[1024] = "";
    size_t n = 0;
    if (physiinter_last_error_message(msg, sizeof msg, &n) != PHYSIINTER_OK) msg[0] = '\0';
    fprintf(stderr, "generate: %s failed (status %u): %s\n", what, (unsigned)st, msg);
    return 1;
}

static uint8_t on_progress(const physiinter_progress *p, void *user_data) {
    int *last_pct = (int *)user_data;
    int pct = (int)(p->fraction * 100.0f + 0.5f);
    if (pct / 10 != *last_pct / 10 || pct == 100) {
        fprintf(stderr, "  %3d%%  stage %u  step %u/%u\n", pct, (unsigned)p->stage,
                (unsigned)p->step, (unsigned)p->total_steps);
        *last_pct = pct;
    }
    return 1; /* continue */
}

int main(int argc, char **argv) {
    const char *model = NULL, *prefix = "generated", *prompt = NULL;
    float seconds = 4.0f;
    unsigned long long seed = 0;
    int physics = 1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-m") && i + 1 < argc) model = argv[++i];
        else if (!strcmp(argv[i], "-o") && i + 1 < argc) prefix = argv[++i];
        else if (!strcmp(argv[i], "-s") && i + 1 < argc) seconds = strtof(argv[++i], NULL);
        else if (!strcmp(argv[i], "--seed") && i + 1 < argc) seed = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--no-physics")) physics = 0;
        else if (argv[i][0] == '-') { fprintf(stderr, "generate: unknown option %s\n", argv[i]); return 2; }
        else prompt = argv[i];
    }
    if (!prompt) {
        fprintf(stderr, "usage: generate [-m MODEL] [-o PREFIX] [-s SECONDS] [--seed N] [--no-physics] PROMPT\n");
        return 2;
    }
    if (physiinter_abi_version() != PHYSIINTER_ABI_VERSION) {
        fprintf(stderr, "generate: library ABI %u, header ABI %u\n",
                (unsigned)physiinter_abi_version(), (unsigned)PHYSIINTER_ABI_VERSION);
        return 1;
    }

    physiinter_generator_config cfg;
    physiinter_status st = physiinter_generator_config_default(&cfg);
    if (st != PHYSIINTER_OK) return fail("physiinter_generator_config_default", st);
    cfg.model_dir = model;
    const physiinter_generator *gen = NULL;
    st = physiinter_generator_new(&cfg, &gen);
    if (st != PHYSIINTER_OK) return fail("physiinter_generator_new", st);

    physiinter_request req;
    physiinter_request_default(&req);
    req.text = prompt;
    req.seconds = seconds;
    req.seed = seed;
    req.physics = (uint8_t)physics;

    int last_pct = -100;
    const physiinter_clip *clip = NULL;
    const physiinter_report *report = NULL;
    fprintf(stderr, "generate: \"%s\" (%.1f s, seed %llu, physics %s)\n", prompt, (double)seconds,
            seed, physics ? "on" : "off");
    st = physiinter_generate(gen, &req, on_progress, &last_pct, &clip, &report);
    int rc = 0;
    if (st != PHYSIINTER_OK) {
        rc = fail("physiinter_generate", st);
        goto done;
    }

    uint32_t persons = 0, frames = 0;
    float fps = 0.0f;
    physiinter_clip_persons(clip, &persons);
    physiinter_clip_frames(clip, &frames);
    physiinter_clip_fps(clip, &fps);

    /* Root trajectory summary from the positions (caller-owned buffer, size query first). */
    size_t need = 0;
    physiinter_clip_positions(clip, NULL, 0, &need);
    float *pos = (float *)malloc(need * sizeof *pos);
    if (!pos) { rc = 1; goto done; }
    size_t written = 0;
    st = physiinter_clip_positions(clip, pos, need, &written);
    if (st != PHYSIINTER_OK) { free(pos); rc = fail("physiinter_clip_positions", st); goto done; }
    for (uint32_t p = 0; p < persons; p++) {
        const float *first = pos + ((size_t)p * frames + 0) * PHYSIINTER_NUM_JOINTS * 3;
        const float *last = pos + ((size_t)p * frames + frames - 1) * PHYSIINTER_NUM_JOINTS * 3;
        printf("person %u: root (%.3f, %.3f, %.3f) -> (%.3f, %.3f, %.3f)\n", (unsigned)p,
               (double)first[0], (double)first[1], (double)first[2], (double)last[0],
               (double)last[1], (double)last[2]);
    }
    free(pos);

    size_t n_files = 0;
    st = physiinter_clip_save_bvh(clip, prefix, &n_files);
    if (st != PHYSIINTER_OK) { rc = fail("physiinter_clip_save_bvh", st); goto done; }
    printf("clip: %u persons x %u frames at %.1f fps -> %zu BVH files %s_0.bvh ...\n",
           (unsigned)persons, (unsigned)frames, (double)fps, n_files, prefix);

    size_t json_len = 0;
    physiinter_report_json(report, NULL, 0, &json_len);
    char *json = (char *)malloc(json_len + 1);
    if (json && physiinter_report_json(report, json, json_len + 1, &json_len) == PHYSIINTER_OK)
        printf("report: %s\n", json);
    free(json);

done:
    physiinter_report_free(report);
    physiinter_clip_free(clip);
    physiinter_generator_free(gen);
    return rc;
}

/* C ABI test of the generator: open a random-weight model bundle, generate a short clip
 * (blocking, with a progress callback that counts steps and later cancels), check the clip's
 * shape and finiteness, read the report, run and cancel jobs, and check the error paths.
 * Run by tests/c/run.sh. The bundle: $PHYSIINTER_TEST_BUNDLE, else models/tiny-random (from
 * `python3 -m training.export --random --out models/tiny-random`, done by scripts/setup.sh);
 * the ONNX Runtime library is found as the library does ($PHYSIINTER_ORT_LIB, then .ort/). */
#define _POSIX_C_SOURCE 200809L
#include "physiinter.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"

static void last_error(char *buf, size_t n) {
    size_t written = 0;
    if (physiinter_last_error_message(buf, n, &written) != PHYSIINTER_OK) buf[0] = '\0';
}

struct counter {
    int calls;
    uint32_t last_step;
    uint32_t max_step;
    uint32_t cancel_after; /* cancel once this many denoising steps are done (0 = never) */
    float last_fraction;
    int fraction_decreased;
};

static uint8_t on_progress(const physiinter_progress *p, void *user_data) {
    struct counter *c = (struct counter *)user_data;
    c->calls++;
    if (p->fraction < c->last_fraction) c->fraction_decreased = 1;
    c->last_fraction = p->fraction;
    if (p->stage == PHYSIINTER_STAGE_DENOISE) {
        c->last_step = p->step;
        if (p->step > c->max_step) c->max_step = p->step;
        if (c->cancel_after > 0 && p->step >= c->cancel_after) return 0;
    }
    return 1;
}

static void sleep_ms(long ms) {
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Whether two clips of the same shape have bit-identical joint positions. */
static int same_positions(const physiinter_clip *x, const physiinter_clip *y) {
    size_t na = 0, nb = 0;
    physiinter_clip_positions(x, NULL, 0, &na);
    physiinter_clip_positions(y, NULL, 0, &nb);
    if (na != nb || na == 0) return 0;
    float *a = (float *)malloc(na * sizeof(float));
    float *b = (float *)malloc(na * sizeof(float));
    int same = a && b && physiinter_clip_positions(x, a, na, &na) == PHYSIINTER_OK &&
               physiinter_clip_positions(y, b, nb, &nb) == PHYSIINTER_OK &&
               memcmp(a, b, na * sizeof(float)) == 0;
    free(a);
    free(b);
    return same;
}

static void check_clip(const physiinter_clip *clip, uint32_t persons, uint32_t frames) {
    uint32_t p = 0, f = 0;
    float fps = 0.0f;
    CHECK_STATUS(physiinter_clip_persons(clip, &p), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_clip_frames(clip, &f), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_clip_fps(clip, &fps), PHYSIINTER_OK);
    CHECK(p == persons);
    CHECK(f == frames);
    CHECK(fps == 30.0f);
    size_t n = 0;
    CHECK_STATUS(physiinter_clip_positions(clip, NULL, 0, &n), PHYSIINTER_OK);
    CHECK(n == (size_t)persons * frames * PHYSIINTER_NUM_JOINTS * 3);
    float *pos = (float *)malloc(n * sizeof(float));
    size_t written = 0;
    CHECK_STATUS(physiinter_clip_positions(clip, pos, n, &written), PHYSIINTER_OK);
    CHECK(written == n);
    int finite = 1;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(pos[i])) finite = 0;
    CHECK(finite);
    free(pos);
    CHECK_STATUS(physiinter_clip_rotations(clip, NULL, 0, &n), PHYSIINTER_OK);
    float *rot = (float *)malloc(n * sizeof(float));
    CHECK_STATUS(physiinter_clip_rotations(clip, rot, n, &written), PHYSIINTER_OK);
    int unit = 1;
    for (size_t i = 0; i + 3 < n; i += 4) {
        double len = sqrt((double)rot[i] * rot[i] + (double)rot[i + 1] * rot[i + 1] +
                          (double)rot[i + 2] * rot[i + 2] + (double)rot[i + 3] * rot[i + 3]);
        if (!(fabs(len - 1.0) < 1e-3)) unit = 0;
    }
    CHECK(unit);
    free(rot);
}

int main(int argc, char **argv) {
    (void)argc;
    (void)argv;
    const char *bundle = getenv("PHYSIINTER_TEST_BUNDLE");
    if (!bundle || !*bundle) bundle = "models/tiny-random";
    char msg[2048];

    /* Config defaults and error paths of the constructor. */
    physiinter_generator_config cfg;
    CHECK_STATUS(physiinter_generator_config_default(&cfg), PHYSIINTER_OK);
    CHECK(cfg.struct_size == sizeof cfg);
    CHECK(cfg.threads == 0 && cfg.model_dir == NULL && cfg.ort_library == NULL);
    CHECK_STATUS((physiinter_generator_config_default)(NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_generator_config_default_sized(NULL, sizeof cfg), PHYSIINTER_NULL_ARGUMENT);

    const physiinter_generator *gen = NULL;
    cfg.threads = 2;
    cfg.model_dir = "/nonexistent/bundle";
    CHECK_STATUS(physiinter_generator_new(&cfg, &gen), PHYSIINTER_MODEL_ERROR);
    CHECK(gen == NULL);
    last_error(msg, sizeof msg);
    CHECK(strstr(msg, "not found") != NULL);
    cfg.model_dir = bundle;
    cfg.ort_library = "/nonexistent/libonnxruntime.so";
    CHECK_STATUS(physiinter_generator_new(&cfg, &gen), PHYSIINTER_MODEL_ERROR);
    last_error(msg, sizeof msg);
    CHECK(strstr(msg, "ONNX Runtime library not found") != NULL);
    cfg.ort_library = NULL;
    physiinter_generator_config bad = cfg;
    bad.struct_size = 0;
    CHECK_STATUS(physiinter_generator_new(&bad, &gen), PHYSIINTER_INVALID_STRUCT_SIZE);
    CHECK_STATUS(physiinter_generator_new(&cfg, NULL), PHYSIINTER_NULL_ARGUMENT);

    CHECK_STATUS(physiinter_generator_new(&cfg, &gen), PHYSIINTER_OK);
    if (!gen) {
        last_error(msg, sizeof msg);
        fprintf(stderr, "cannot open bundle %s: %s\n", bundle, msg);
        return 1;
    }

    /* A short clip, blocking, with progress. */
    physiinter_request req;
    CHECK_STATUS(physiinter_request_default(&req), PHYSIINTER_OK);
    CHECK(req.struct_size == sizeof req && req.physics == 1 && req.guidance < 0.0f);
    req.text = "two people shake hands";
    req.frames = 30;
    req.steps = 5;
    req.seed = 42;
    req.physics = 0;
    struct counter c = {0, 0, 0, 0, 0.0f, 0};
    const physiinter_clip *clip = NULL;
    const physiinter_report *report = NULL;
    CHECK_STATUS(physiinter_generate(gen, &req, on_progress, &c, &clip, &report), PHYSIINTER_OK);
    CHECK(clip != NULL && report != NULL);
    CHECK(c.max_step == 5);
    CHECK(c.calls >= 7);
    CHECK(!c.fraction_decreased && c.last_fraction == 1.0f);
    if (clip) check_clip(clip, 2, 30);

    size_t n = 0;
    CHECK_STATUS(physiinter_report_json(report, NULL, 0, &n), PHYSIINTER_OK);
    char *json = (char *)malloc(n + 1);
    CHECK_STATUS(physiinter_report_json(report, json, n + 1, &n), PHYSIINTER_OK);
    CHECK(strstr(json, "\"frames\":30") != NULL);
    CHECK(strstr(json, "\"steps\":5") != NULL);
    CHECK(strstr(json, "\"timings\"") != NULL);
    free(json);
    physiinter_report_free(report);

    /* Same request, same seed: the same clip; one person on request. */
    const physiinter_clip *again = NULL;
    CHECK_STATUS(physiinter_generate(gen, &req, NULL, NULL, &again, NULL), PHYSIINTER_OK);
    if (clip && again) CHECK(same_positions(clip, again));
    physiinter_clip_free(again);

    /* keep_model_height + keep_model_jitter: the model's own clip (not shifted onto the floor,
       not smoothed) differs from the default one, and its report records no shift. */
    physiinter_request own = req;
    own.keep_model_height = 1;
    own.keep_model_jitter = 1;
    const physiinter_clip *ownclip = NULL;
    const physiinter_report *ownrep = NULL;
    CHECK_STATUS(physiinter_generate(gen, &own, NULL, NULL, &ownclip, &ownrep), PHYSIINTER_OK);
    if (clip && ownclip) CHECK(!same_positions(clip, ownclip));
    if (ownrep) {
        size_t nj = 0;
        physiinter_report_json(ownrep, NULL, 0, &nj);
        char *oj = (char *)malloc(nj + 1);
        CHECK_STATUS(physiinter_report_json(ownrep, oj, nj + 1, &nj), PHYSIINTER_OK);
        CHECK(strstr(oj, "\"ground_shift_mm\":[0.0,0.0]") != NULL);
        free(oj);
    }
    physiinter_clip_free(ownclip);
    physiinter_report_free(ownrep);
    physiinter_request one = req;
    one.persons = 1;
    one.frames = 0;
    one.seconds = 1.0f;
    const physiinter_clip *single = NULL;
    CHECK_STATUS(physiinter_generate(gen, &one, NULL, NULL, &single, NULL), PHYSIINTER_OK);
    if (single) check_clip(single, 1, 30);
    physiinter_clip_free(single);

    physiinter_request rot = req;
    rot.from_rotations = 1;
    const physiinter_clip *rclip = NULL;
    CHECK_STATUS(physiinter_generate(gen, &rot, NULL, NULL, &rclip, NULL), PHYSIINTER_OK);
    if (rclip) check_clip(rclip, 2, 30);
    physiinter_clip_free(rclip);

    /* Cancel from the callback: no denoising step after the one that cancelled. */
    struct counter cc = {0, 0, 0, 2, 0.0f, 0};
    const physiinter_clip *none = NULL;
    CHECK_STATUS(physiinter_generate(gen, &req, on_progress, &cc, &none, NULL), PHYSIINTER_CANCELLED);
    CHECK(none == NULL);
    CHECK(cc.max_step == 2);

    /* Bad requests: clear statuses, and the generator stays usable. */
    physiinter_request r = req;
    r.text = "   ";
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_ARGUMENT);
    CHECK_STATUS(physiinter_generator_last_error(gen, msg, sizeof msg, &n), PHYSIINTER_OK);
    CHECK(strstr(msg, "empty") != NULL);
    r.text = NULL;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_NULL_ARGUMENT);
    r = req;
    r.frames = 100000;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_LIMIT_EXCEEDED);
    r = req;
    r.persons = 3;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_ARGUMENT);
    r = req;
    r.from_rotations = 7;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_ARGUMENT);
    r = req;
    r.keep_model_height = 2;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_ARGUMENT);
    /* A malformed request is refused before it reaches the generator: the thread's last error. */
    CHECK_STATUS(physiinter_last_error_message(msg, sizeof msg, &n), PHYSIINTER_OK);
    CHECK(strstr(msg, "keep_model_height") != NULL);
    r = req;
    r.keep_model_jitter = 255;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_ARGUMENT);
    /* A malformed request is refused before it reaches the generator: the thread's last error. */
    CHECK_STATUS(physiinter_last_error_message(msg, sizeof msg, &n), PHYSIINTER_OK);
    CHECK(strstr(msg, "keep_model_jitter") != NULL);
    r = req;
    r.reserved[3] = 1;
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_ARGUMENT);
    r = req;
    r.text = "\xff\xfe not utf-8";
    CHECK_STATUS(physiinter_generate(gen, &r, NULL, NULL, &none, NULL), PHYSIINTER_INVALID_UTF8);
    CHECK_STATUS(physiinter_generate(NULL, &req, NULL, NULL, &none, NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_generate(gen, NULL, NULL, NULL, &none, NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_generate(gen, &req, NULL, NULL, NULL, NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_generate((const physiinter_generator *)clip, &req, NULL, NULL, &none, NULL),
                 PHYSIINTER_INVALID_HANDLE);
    CHECK(none == NULL);

    /* A job: submit, poll until finished, take; the result equals the blocking one. */
    const physiinter_job *job = NULL;
    CHECK_STATUS(physiinter_generate_submit(gen, &req, &job), PHYSIINTER_OK);
    physiinter_progress pr;
    uint8_t finished = 0;
    for (int i = 0; i < 30000 && !finished; i++) {
        CHECK_STATUS(physiinter_job_poll(job, &pr, &finished), PHYSIINTER_OK);
        if (!finished) sleep_ms(1);
    }
    CHECK(finished == 1);
    CHECK(pr.stage == PHYSIINTER_STAGE_DONE && pr.fraction == 1.0f);
    const physiinter_clip *jclip = NULL;
    CHECK_STATUS(physiinter_job_take(job, &jclip, NULL), PHYSIINTER_OK);
    if (jclip) check_clip(jclip, 2, 30);
    const physiinter_clip *twice = NULL;
    CHECK_STATUS(physiinter_job_take(job, &twice, NULL), PHYSIINTER_INVALID_ARGUMENT);
    physiinter_clip_free(jclip);
    physiinter_job_free(job);

    /* A long job, cancelled once denoising has started: it stops within one step. */
    physiinter_request lng = req;
    lng.steps = 1000;
    lng.frames = 300;
    CHECK_STATUS(physiinter_generate_submit(gen, &lng, &job), PHYSIINTER_OK);
    const physiinter_clip *tmp = NULL;
    pr.step = 0;
    for (int i = 0; i < 60000 && pr.step < 1; i++) {
        physiinter_job_poll(job, &pr, NULL);
        if (pr.step < 1) sleep_ms(1);
    }
    CHECK(pr.step >= 1);
    CHECK_STATUS(physiinter_job_take(job, &tmp, NULL), PHYSIINTER_INVALID_ARGUMENT); /* not finished */
    uint32_t at_cancel = pr.step;
    CHECK_STATUS(physiinter_job_cancel(job), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_job_wait(job, &tmp, NULL), PHYSIINTER_CANCELLED);
    CHECK(tmp == NULL);
    CHECK_STATUS(physiinter_job_poll(job, &pr, &finished), PHYSIINTER_OK);
    CHECK(finished == 1 && pr.step <= at_cancel + 1 && pr.step < 1000);
    physiinter_job_free(job);
    /* Freeing a running job cancels it; the generator may be freed before its jobs. */
    CHECK_STATUS(physiinter_generate_submit(gen, &lng, &job), PHYSIINTER_OK);
    physiinter_generator_free(gen);
    physiinter_job_free(job);
    physiinter_job_free(NULL);
    physiinter_generator_free(NULL);
    physiinter_report_free(NULL);
    physiinter_clip_free(clip);

    printf("test_generate: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}

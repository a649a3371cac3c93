/* C ABI test of the options-struct initialisers: physiinter_<x>_default_sized(out, size) for
 * the four size-versioned structs (BVH options, generator config, request, tracker config)
 * and the header's physiinter_<x>_default(out) macros that call them with sizeof *(out).
 *
 * A caller built against an older, smaller header is simulated by a buffer that holds only
 * the first N bytes of the struct followed by guard bytes: exactly N bytes must be written
 * (guards intact), struct_size == N, and the struct must then be accepted by the function
 * that reads it, with the library defaults for the fields it lacks (the guard bytes after it
 * hold values the library would refuse, so reading them would fail the call). Bad sizes,
 * NULL and misaligned pointers give a status and write nothing. Run by tests/c/run.sh
 * (strict warnings, valgrind, ASan/UBSan). argv[1]: the CMU data directory; the model
 * bundle: $PHYSIINTER_TEST_BUNDLE, else models/tiny-random (as test_generate.c). */
#define _POSIX_C_SOURCE 200809L
#include "physiinter.h"

#include <stdalign.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

#ifndef physiinter_bvh_options_default
#error "physiinter.h must define the physiinter_bvh_options_default macro"
#endif
#ifndef physiinter_generator_config_default
#error "physiinter.h must define the physiinter_generator_config_default macro"
#endif
#ifndef physiinter_request_default
#error "physiinter.h must define the physiinter_request_default macro"
#endif
#ifndef physiinter_tracker_config_default
#error "physiinter.h must define the physiinter_tracker_config_default macro"
#endif

#define GUARD 0xFF /* as floats NaN, as flags 255, as sizes/counts huge: all refused */
#define SLACK 64   /* guard bytes after the largest struct */
#define XSTR(x) STR(x)
#define STR(x) #x

/* One aligned scratch buffer, large enough for every struct plus guard bytes. */
static union {
    max_align_t align;
    unsigned char b[512];
} scratch;

static char data_dir[1024];

static int all_guard(const unsigned char *p, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (p[i] != GUARD) return 0;
    return 1;
}

static uint32_t size_field(const unsigned char *p) {
    uint32_t s;
    memcpy(&s, p, sizeof s);
    return s;
}

/* ---------------------------------------------------------------- the four structs */

/* Typed wrappers, so one table drives the generic checks without calling a function through
 * an incompatible pointer type. `full` calls the old symbol (name in parentheses). */
static physiinter_status bvh_sized(void *p, size_t n) {
    return physiinter_bvh_options_default_sized((physiinter_bvh_options *)p, n);
}
static physiinter_status bvh_full(void *p) {
    return (physiinter_bvh_options_default)((physiinter_bvh_options *)p);
}
static physiinter_status gen_sized(void *p, size_t n) {
    return physiinter_generator_config_default_sized((physiinter_generator_config *)p, n);
}
static physiinter_status gen_full(void *p) {
    return (physiinter_generator_config_default)((physiinter_generator_config *)p);
}
static physiinter_status req_sized(void *p, size_t n) {
    return physiinter_request_default_sized((physiinter_request *)p, n);
}
static physiinter_status req_full(void *p) {
    return (physiinter_request_default)((physiinter_request *)p);
}
static physiinter_status trk_sized(void *p, size_t n) {
    return physiinter_tracker_config_default_sized((physiinter_tracker_config *)p, n);
}
static physiinter_status trk_full(void *p) {
    return (physiinter_tracker_config_default)((physiinter_tracker_config *)p);
}

struct kind {
    const char *name;
    size_t size, align;
    physiinter_status (*sized)(void *, size_t);
    physiinter_status (*full)(void *);
    size_t cuts[3]; /* sizes that end inside a field (besides 0..3 and size - 1) */
};

static const struct kind KINDS[] = {
    {"physiinter_bvh_options", sizeof(physiinter_bvh_options), alignof(physiinter_bvh_options),
     bvh_sized, bvh_full, {6, 9, 14}},
    /* 12: half of the `model_dir` pointer; 20: half of `ort_library` */
    {"physiinter_generator_config", sizeof(physiinter_generator_config),
     alignof(physiinter_generator_config), gen_sized, gen_full, {12, 20, 4}},
    /* 12: half of the `text` pointer; 28: half of `seed` */
    {"physiinter_request", sizeof(physiinter_request), alignof(physiinter_request), req_sized,
     req_full, {12, 28, 44}},
    {"physiinter_tracker_config", sizeof(physiinter_tracker_config),
     alignof(physiinter_tracker_config), trk_sized, trk_full, {5, 282, 330}},
};

/* Every valid size of an older struct writes exactly that many bytes of the defaults; a
 * larger size writes the library's struct; bad sizes, NULL and a misaligned `out` write
 * nothing. */
static void test_sizes(const struct kind *k) {
    unsigned char ref[512], old_sym[512];
    unsigned char *buf = scratch.b;
    size_t n;
    int exact = 1, sized_ok = 1, guards = 1, values = 1;
    CHECK(k->size + SLACK <= sizeof scratch.b && k->align >= 4);

    /* the reference: the whole struct, through _sized and through the old symbol */
    memset(buf, GUARD, sizeof scratch.b);
    CHECK_STATUS(k->sized(buf, k->size), PHYSIINTER_OK);
    CHECK(size_field(buf) == k->size);
    CHECK(all_guard(buf + k->size, SLACK));
    memcpy(ref, buf, k->size);
    memset(buf, GUARD, sizeof scratch.b);
    CHECK_STATUS(k->full(buf), PHYSIINTER_OK);
    memcpy(old_sym, buf, k->size);
    CHECK(memcmp(ref, old_sym, k->size) == 0);

    /* every older size: exactly n bytes, struct_size = n, the default values */
    for (n = k->align; n < k->size; n += k->align) {
        if (n < 4) continue;
        memset(buf, GUARD, sizeof scratch.b);
        if (k->sized(buf, n) != PHYSIINTER_OK) {
            if (sized_ok) fprintf(stderr, "   %s: size %zu refused\n", k->name, n);
            sized_ok = 0;
            continue;
        }
        if (size_field(buf) != n) {
            if (exact) fprintf(stderr, "   %s: size %zu: struct_size %u\n", k->name, n, size_field(buf));
            exact = 0;
        }
        if (memcmp(buf + 4, ref + 4, n - 4) != 0) values = 0;
        if (!all_guard(buf + n, sizeof scratch.b - n)) {
            if (guards) fprintf(stderr, "   %s: size %zu: a byte past the struct was written\n", k->name, n);
            guards = 0;
        }
    }
    CHECK(sized_ok);
    CHECK(exact);
    CHECK(values);
    CHECK(guards);

    /* a newer caller's larger struct: the library's struct, its size, the rest untouched */
    memset(buf, GUARD, sizeof scratch.b);
    CHECK_STATUS(k->sized(buf, k->size + SLACK / 2), PHYSIINTER_OK);
    CHECK(size_field(buf) == k->size);
    CHECK(memcmp(buf + 4, ref + 4, k->size - 4) == 0);
    CHECK(all_guard(buf + k->size, SLACK));

    /* bad sizes: refused, nothing written, the message names the size and the struct */
    {
        size_t bad[] = {0, 1, 3, k->size - 1, k->cuts[0], k->cuts[1], k->cuts[2]};
        char needle[64];
        for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            memset(buf, GUARD, sizeof scratch.b);
            CHECK_STATUS(k->sized(buf, bad[i]), PHYSIINTER_INVALID_STRUCT_SIZE);
            snprintf(needle, sizeof needle, "`size` is %zu", bad[i]);
            CHECK(last_error_has(needle) && last_error_has(k->name));
            CHECK(all_guard(buf, sizeof scratch.b));
        }
    }
    /* NULL and a misaligned out */
    CHECK_STATUS(k->sized(NULL, k->size), PHYSIINTER_NULL_ARGUMENT);
    CHECK(last_error_has("`out`"));
    memset(buf, GUARD, sizeof scratch.b);
    CHECK_STATUS(k->sized(buf + 2, k->size), PHYSIINTER_INVALID_ARGUMENT);
    CHECK(last_error_has("misaligned"));
    CHECK(all_guard(buf, sizeof scratch.b));
    printf("   %s: %zu bytes (alignment %zu): every older size, a larger one, bad sizes\n",
           k->name, k->size, k->align);
}

/* ---------------------------------------------------------------- the macros */

static void test_macros(void) {
    physiinter_bvh_options o;
    physiinter_generator_config g;
    physiinter_request r, r_old, reqs[2];
    physiinter_tracker_config t;
    physiinter_request *p = reqs;
    physiinter_status (*fp)(physiinter_request *) = physiinter_request_default;

    /* what the plain call compiles to */
    CHECK(strstr(XSTR(physiinter_request_default(&r)), "physiinter_request_default_sized") != NULL);
    CHECK(strstr(XSTR(physiinter_request_default(&r)), "sizeof") != NULL);
    CHECK(strstr(XSTR((physiinter_request_default)(&r)), "_sized") == NULL);

    memset(&o, GUARD, sizeof o);
    memset(&g, GUARD, sizeof g);
    memset(&r, GUARD, sizeof r);
    memset(&t, GUARD, sizeof t);
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_generator_config_default(&g), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_request_default(&r), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_tracker_config_default(&t), PHYSIINTER_OK);
    CHECK(o.struct_size == sizeof o && o.target_fps == 30.0f && o.calibrate_floor == 1);
    CHECK(g.struct_size == sizeof g && g.model_dir == NULL && g.ort_library == NULL);
    CHECK(r.struct_size == sizeof r && r.text == NULL && r.physics == 1 && r.guidance < 0.0f);
    CHECK(t.struct_size == sizeof t && t.physics_hz >= 10.0f && t.reserved2[0] == 0);

    /* the old symbol is still reachable: by name in parentheses and as a function pointer */
    memset(&r_old, GUARD, sizeof r_old);
    CHECK_STATUS((physiinter_request_default)(&r_old), PHYSIINTER_OK);
    CHECK(memcmp(&r, &r_old, sizeof r) == 0);
    memset(&r_old, GUARD, sizeof r_old);
    CHECK_STATUS(fp(&r_old), PHYSIINTER_OK);
    CHECK(memcmp(&r, &r_old, sizeof r) == 0);
    CHECK_STATUS((physiinter_request_default)(NULL), PHYSIINTER_NULL_ARGUMENT);

    /* the argument is evaluated once (sizeof does not evaluate it) */
    memset(reqs, GUARD, sizeof reqs);
    CHECK_STATUS(physiinter_request_default(p++), PHYSIINTER_OK);
    CHECK(p == reqs + 1);
    CHECK(reqs[0].struct_size == sizeof reqs[0] && reqs[1].struct_size == 0xFFFFFFFFu);
}

/* ---------------------------------------------------------------- readers */

static const physiinter_clip *load_one(const physiinter_bvh_options *o, physiinter_status *st) {
    char path[1200];
    const char *paths[1];
    const physiinter_clip *clip = NULL;
    snprintf(path, sizeof path, "%s/%s", data_dir, "20_02.bvh");
    paths[0] = path;
    *st = physiinter_clip_load_bvh(paths, 1, o, &clip);
    return clip;
}

static float *positions(const physiinter_clip *clip, size_t *n) {
    size_t w = 0;
    float *p;
    *n = 0;
    physiinter_clip_positions(clip, NULL, 0, n);
    p = (float *)malloc(*n * sizeof(float));
    if (p && physiinter_clip_positions(clip, p, *n, &w) != PHYSIINTER_OK) *n = 0;
    return p;
}

/* An older caller's BVH options (8 and 12 bytes) load the same clip as the defaults. */
static void test_bvh_reader(void) {
    physiinter_bvh_options *o = (physiinter_bvh_options *)scratch.b;
    physiinter_status st;
    size_t nd = 0, n = 0;
    const physiinter_clip *def = load_one(NULL, &st), *clip;
    float *pd, *p;
    CHECK(st == PHYSIINTER_OK && def != NULL);
    if (!def) return;
    pd = positions(def, &nd);
    CHECK(nd > 0);
    for (size_t size = 8; size <= 12; size += 4) {
        memset(scratch.b, GUARD, sizeof scratch.b);
        CHECK_STATUS(physiinter_bvh_options_default_sized(o, size), PHYSIINTER_OK);
        CHECK(o->struct_size == size && o->calibrate_floor == GUARD);
        clip = load_one(o, &st);
        CHECK_STATUS(st, PHYSIINTER_OK);
        p = clip ? positions(clip, &n) : NULL;
        CHECK(p && n == nd && memcmp(p, pd, n * sizeof(float)) == 0);
        free(p);
        physiinter_clip_free(clip);
        /* the same bytes as a full-size struct are refused: the guards would have been read */
        o->struct_size = sizeof *o;
        clip = load_one(o, &st);
        CHECK(st == PHYSIINTER_INVALID_ARGUMENT && clip == NULL);
    }
    free(pd);
    physiinter_clip_free(def);
}

/* Pelvis positions after 10 ticks standing in the rest pose, 2 agents. */
static int run_tracker(const physiinter_body_model *model, const physiinter_tracker_config *c,
                       float out[2 * PHYSIINTER_NUM_JOINTS * 3]) {
    float root[6] = {-1.0f, 0.95f, 0.0f, 1.0f, 0.95f, 0.0f};
    float local[2 * PHYSIINTER_NUM_JOINTS * 4], out_local[2 * PHYSIINTER_NUM_JOINTS * 4], vel[6];
    physiinter_tracker *t = NULL;
    int ok = 1;
    memset(local, 0, sizeof local);
    for (int j = 0; j < 2 * PHYSIINTER_NUM_JOINTS; j++) local[j * 4 + 3] = 1.0f;
    if (physiinter_tracker_new(model, c, 2, &t) != PHYSIINTER_OK) return 0;
    for (int i = 0; i < 10 && ok; i++)
        ok = physiinter_tracker_step_rotations(t, root, 6, local, sizeof local / sizeof(float),
                                               1.0f / 60.0f, out, 2 * PHYSIINTER_NUM_JOINTS * 3,
                                               out_local, sizeof out_local / sizeof(float), vel,
                                               6) == PHYSIINTER_OK;
    physiinter_tracker_free(t);
    return ok;
}

/* An older caller's tracker config (the 280-byte layout, and one of 8 bytes) builds a body
 * model and a tracker that simulate exactly as with the defaults. */
static void test_tracker_reader(void) {
    physiinter_tracker_config *c = (physiinter_tracker_config *)scratch.b;
    const physiinter_body_model *model = NULL, *m = NULL;
    physiinter_tracker *t = NULL;
    float want[2 * PHYSIINTER_NUM_JOINTS * 3], got[2 * PHYSIINTER_NUM_JOINTS * 3];
    const size_t sizes[] = {280, 8};
    CHECK_STATUS(physiinter_body_model_new(NULL, &model), PHYSIINTER_OK);
    if (!model) return;
    CHECK(run_tracker(model, NULL, want));
    for (size_t i = 0; i < 2; i++) {
        memset(scratch.b, GUARD, sizeof scratch.b);
        CHECK_STATUS(physiinter_tracker_config_default_sized(c, sizes[i]), PHYSIINTER_OK);
        CHECK(c->struct_size == sizes[i] && c->reserved2[0] == GUARD);
        CHECK_STATUS(physiinter_body_model_new(c, &m), PHYSIINTER_OK);
        physiinter_body_model_free(m);
        memset(got, 0, sizeof got);
        CHECK(run_tracker(model, c, got));
        CHECK(memcmp(got, want, sizeof got) == 0);
        c->struct_size = sizeof *c;
        CHECK(physiinter_tracker_new(model, c, 2, &t) != PHYSIINTER_OK && t == NULL);
    }
    physiinter_body_model_free(model);
}

/* An older caller's generator config (16 bytes: no `ort_library`) opens the bundle, and an
 * older caller's request (40 bytes: no flags) generates the same clip as the defaults. */
static void test_generator_reader(const char *bundle) {
    union {
        physiinter_generator_config c;
        unsigned char b[sizeof(physiinter_generator_config) + SLACK];
    } gc;
    union {
        physiinter_request r;
        unsigned char b[sizeof(physiinter_request) + SLACK];
    } rq;
    physiinter_request full;
    const physiinter_generator *gen = NULL, *gen2 = NULL;
    const physiinter_clip *a = NULL, *b = NULL;
    const physiinter_report *rep = NULL;
    size_t na = 0, nb = 0;

    memset(&gc, GUARD, sizeof gc);
    CHECK_STATUS(physiinter_generator_config_default_sized(&gc.c, 16), PHYSIINTER_OK);
    CHECK(gc.c.struct_size == 16 && gc.c.threads == 0 && gc.c.model_dir == NULL);
    CHECK(all_guard(gc.b + 16, sizeof gc - 16));
    gc.c.model_dir = bundle;
    gc.c.threads = 1;
    /* after the caller's 16 bytes: a library path that does not exist, which must not be read */
    gc.c.ort_library = "/nonexistent/libonnxruntime.so";
    CHECK_STATUS(physiinter_generator_new(&gc.c, &gen), PHYSIINTER_OK);
    if (!gen) return;
    gc.c.struct_size = sizeof gc.c;
    CHECK_STATUS(physiinter_generator_new(&gc.c, &gen2), PHYSIINTER_MODEL_ERROR);
    CHECK(gen2 == NULL);

    memset(&rq, GUARD, sizeof rq);
    CHECK_STATUS(physiinter_request_default_sized(&rq.r, 40), PHYSIINTER_OK);
    CHECK(rq.r.struct_size == 40 && rq.r.text == NULL && rq.r.guidance < 0.0f);
    CHECK(rq.r.physics == GUARD && all_guard(rq.b + 40, sizeof rq - 40));
    rq.r.text = "two people shake hands";
    rq.r.frames = 30;
    rq.r.steps = 2;
    rq.r.seed = 7;
    CHECK_STATUS(physiinter_generate(gen, &rq.r, NULL, NULL, &a, &rep), PHYSIINTER_OK);
    if (rep) {
        size_t n = 0;
        char *json;
        physiinter_report_json(rep, NULL, 0, &n);
        json = (char *)malloc(n + 1);
        CHECK_STATUS(physiinter_report_json(rep, json, n + 1, &n), PHYSIINTER_OK);
        CHECK(strstr(json, "\"physics\":true") != NULL); /* the default, not the guard's 255 */
        free(json);
    }
    physiinter_report_free(rep);
    CHECK_STATUS(physiinter_request_default(&full), PHYSIINTER_OK);
    full.text = rq.r.text;
    full.frames = 30;
    full.steps = 2;
    full.seed = 7;
    CHECK_STATUS(physiinter_generate(gen, &full, NULL, NULL, &b, NULL), PHYSIINTER_OK);
    if (a && b) {
        float *pa = positions(a, &na), *pb = positions(b, &nb);
        CHECK(na > 0 && na == nb && memcmp(pa, pb, na * sizeof(float)) == 0);
        free(pa);
        free(pb);
    }
    physiinter_clip_free(a);
    physiinter_clip_free(b);
    a = NULL;
    rq.r.struct_size = sizeof rq.r;
    CHECK_STATUS(physiinter_generate(gen, &rq.r, NULL, NULL, &a, NULL), PHYSIINTER_INVALID_ARGUMENT);
    CHECK(a == NULL);
    physiinter_generator_free(gen);
}

int main(int argc, char **argv) {
    const char *bundle = getenv("PHYSIINTER_TEST_BUNDLE");
    if (!bundle || !*bundle) bundle = "models/tiny-random";
    if (argc < 2) {
        fprintf(stderr, "usage: %s CMU_DATA_DIR\n", argv[0]);
        return 2;
    }
    snprintf(data_dir, sizeof data_dir, "%s", argv[1]);
    for (size_t i = 0; i < sizeof KINDS / sizeof KINDS[0]; i++) test_sizes(&KINDS[i]);
    test_macros();
    test_bvh_reader();
    test_tracker_reader();
    test_generator_reader(bundle);
    printf("test_defaults: %d checks, %d failures\n", checks, failures);
    return failures ? 1 : 0;
}

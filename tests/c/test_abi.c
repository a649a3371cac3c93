/* C ABI test for the base of the library: status codes and messages, last-error text,
 * versions, BVH options and the clip handle. Calls every function it covers, including the
 * error paths, and asserts the results. Run by tests/c/run.sh (strict warnings, valgrind,
 * ASan/UBSan). Data: ../shared/data/cmu (pass the directory as argv[1]). */
#define _POSIX_C_SOURCE 200809L
#include "physiinter.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"

static const int PARENTS[PHYSIINTER_NUM_JOINTS] = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8,
                                                   9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};

static char data_dir[1024];
static char tmp_dir[1024];

static void path_of(char *out, size_t n, const char *dir, const char *file) {
    snprintf(out, n, "%s/%s", dir, file);
}

static void last_error(char *buf, size_t n) {
    size_t written = 0;
    if (physiinter_last_error_message(buf, n, &written) != PHYSIINTER_OK) buf[0] = '\0';
}

static void write_file(const char *path, const char *data, size_t n) {
    FILE *f = fopen(path, "wb");
    if (!f) {
        perror(path);
        exit(2);
    }
    if (n) fwrite(data, 1, n, f);
    fclose(f);
}

/* ---------------------------------------------------------------- versions and status */

static void test_versions(void) {
    char expect[64];
    const char *v = physiinter_version();
    CHECK(v != NULL);
    snprintf(expect, sizeof expect, "%d.%d.%d", PHYSIINTER_VERSION_MAJOR,
             PHYSIINTER_VERSION_MINOR, PHYSIINTER_VERSION_PATCH);
    CHECK(v && strcmp(v, expect) == 0);
    CHECK(v && strcmp(v, PHYSIINTER_VERSION_STRING) == 0);
    CHECK(physiinter_abi_version() == PHYSIINTER_ABI_VERSION);
}

static const uint32_t KNOWN[] = {
    PHYSIINTER_OK, PHYSIINTER_INVALID_ARGUMENT, PHYSIINTER_NON_FINITE, PHYSIINTER_PARSE_ERROR,
    PHYSIINTER_IO_ERROR, PHYSIINTER_LIMIT_EXCEEDED, PHYSIINTER_MODEL_ERROR,
    PHYSIINTER_RUNTIME_ERROR, PHYSIINTER_SIMULATION_ERROR, PHYSIINTER_CANCELLED,
    PHYSIINTER_NULL_ARGUMENT, PHYSIINTER_PANIC, PHYSIINTER_BUFFER_TOO_SMALL,
    PHYSIINTER_INVALID_HANDLE, PHYSIINTER_INVALID_STRUCT_SIZE, PHYSIINTER_INVALID_UTF8,
    PHYSIINTER_HANDLE_BUSY, PHYSIINTER_INTERNAL_ERROR};
#define N_KNOWN (sizeof KNOWN / sizeof KNOWN[0])

static void test_status_messages(void) {
    char msgs[N_KNOWN][256];
    size_t i, j, n, needed;
    for (i = 0; i < N_KNOWN; i++) {
        n = 12345;
        CHECK_STATUS(physiinter_status_message(KNOWN[i], msgs[i], sizeof msgs[i], &n),
                     PHYSIINTER_OK);
        CHECK(n > 0 && n == strlen(msgs[i]));
        /* size query gives the same length */
        needed = 0;
        CHECK_STATUS(physiinter_status_message(KNOWN[i], NULL, 0, &needed), PHYSIINTER_OK);
        CHECK(needed == n);
        for (j = 0; j < i; j++) CHECK(strcmp(msgs[i], msgs[j]) != 0);
    }
    CHECK(strcmp(msgs[0], "success") == 0);

    /* a buffer one byte short (no room for the NUL): nothing written */
    {
        char small[256];
        size_t len = strlen(msgs[1]);
        memset(small, 'Z', sizeof small);
        n = 777;
        CHECK_STATUS(physiinter_status_message(PHYSIINTER_INVALID_ARGUMENT, small, len, &n),
                     PHYSIINTER_BUFFER_TOO_SMALL);
        CHECK(n == 777);
        for (j = 0; j < sizeof small; j++) CHECK(small[j] == 'Z');
        /* exactly enough */
        CHECK_STATUS(physiinter_status_message(PHYSIINTER_INVALID_ARGUMENT, small, len + 1, &n),
                     PHYSIINTER_OK);
        CHECK(n == len && small[len] == '\0' && strcmp(small, msgs[1]) == 0);
    }

    /* values that are not status codes */
    {
        const uint32_t bad[] = {10, 42, 99, 108, 1000, 0xFFFFFFFFu};
        char buf[64];
        for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            n = 5;
            strcpy(buf, "untouched");
            CHECK_STATUS(physiinter_status_message(bad[i], buf, sizeof buf, &n),
                         PHYSIINTER_INVALID_ARGUMENT);
            CHECK(n == 5 && strcmp(buf, "untouched") == 0);
        }
    }
    /* NULL arguments */
    CHECK_STATUS(physiinter_status_message(0, msgs[0], sizeof msgs[0], NULL),
                 PHYSIINTER_NULL_ARGUMENT);
    n = 0;
    CHECK_STATUS(physiinter_status_message(0, NULL, 10, &n), PHYSIINTER_NULL_ARGUMENT);
}

static void *thread_last_error(void *arg) {
    char buf[256];
    size_t n = 99;
    (void)arg;
    /* a fresh thread has no error text */
    if (physiinter_last_error_message(buf, sizeof buf, &n) != PHYSIINTER_OK) return (void *)1;
    if (n != 0 || buf[0] != '\0') return (void *)2;
    /* its own failure is visible to it */
    if (physiinter_clip_frames(NULL, NULL) != PHYSIINTER_NULL_ARGUMENT) return (void *)3;
    if (physiinter_last_error_message(buf, sizeof buf, &n) != PHYSIINTER_OK) return (void *)4;
    if (strstr(buf, "physiinter_clip_frames") == NULL) return (void *)5;
    return NULL;
}

static void test_last_error(void) {
    char buf[512];
    size_t n = 0, needed = 0;
    uint32_t frames = 77;
    pthread_t t;
    void *ret = (void *)9;

    CHECK_STATUS(physiinter_clip_frames(NULL, &frames), PHYSIINTER_NULL_ARGUMENT);
    CHECK(frames == 77);
    CHECK_STATUS(physiinter_last_error_message(buf, sizeof buf, &n), PHYSIINTER_OK);
    CHECK(n == strlen(buf));
    CHECK(strstr(buf, "physiinter_clip_frames") != NULL);
    CHECK(strstr(buf, "clip") != NULL && strstr(buf, "NULL") != NULL);

    /* size query, short buffer, NULL out_written: none of them changes the text */
    CHECK_STATUS(physiinter_last_error_message(NULL, 0, &needed), PHYSIINTER_OK);
    CHECK(needed == n);
    {
        char small[4] = {'a', 'b', 'c', 'd'};
        size_t w = 3;
        CHECK_STATUS(physiinter_last_error_message(small, sizeof small, &w),
                     PHYSIINTER_BUFFER_TOO_SMALL);
        CHECK(w == 3 && small[0] == 'a' && small[3] == 'd');
    }
    CHECK_STATUS(physiinter_last_error_message(buf, sizeof buf, NULL), PHYSIINTER_NULL_ARGUMENT);
    {
        char again[512];
        CHECK_STATUS(physiinter_last_error_message(again, sizeof again, &n), PHYSIINTER_OK);
        CHECK(strcmp(again, buf) == 0);
    }
    /* a success leaves it unchanged */
    CHECK(physiinter_abi_version() == PHYSIINTER_ABI_VERSION);
    {
        physiinter_bvh_options o;
        char again[512];
        CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
        CHECK_STATUS(physiinter_last_error_message(again, sizeof again, &n), PHYSIINTER_OK);
        CHECK(strcmp(again, buf) == 0);
    }
    /* per thread */
    CHECK(pthread_create(&t, NULL, thread_last_error, NULL) == 0);
    CHECK(pthread_join(t, &ret) == 0);
    CHECK(ret == NULL);
    {
        char again[512];
        CHECK_STATUS(physiinter_last_error_message(again, sizeof again, &n), PHYSIINTER_OK);
        CHECK(strcmp(again, buf) == 0);
    }
}

/* ---------------------------------------------------------------- options */

static void test_options(void) {
    physiinter_bvh_options o;
    memset(&o, 0xAB, sizeof o);
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    CHECK(o.struct_size == sizeof(physiinter_bvh_options));
    CHECK(o.fps_override == 0.0f);
    CHECK(o.target_fps == 30.0f);
    CHECK(o.calibrate_floor == 1);
    CHECK(o.reserved[0] == 0 && o.reserved[1] == 0 && o.reserved[2] == 0);
    /* the exported function of that name (the header's macro of the same name would pass
     * sizeof *(NULL), which does not compile); the _sized variants: tests/c/test_defaults.c */
    CHECK_STATUS((physiinter_bvh_options_default)(NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_bvh_options_default_sized(NULL, sizeof o), PHYSIINTER_NULL_ARGUMENT);
}

/* ---------------------------------------------------------------- clip */

static const physiinter_clip *load2(const char *a, const char *b,
                                    const physiinter_bvh_options *o) {
    char pa[1200], pb[1200];
    const char *paths[2];
    const physiinter_clip *clip = NULL;
    path_of(pa, sizeof pa, data_dir, a);
    path_of(pb, sizeof pb, data_dir, b);
    paths[0] = pa;
    paths[1] = pb;
    CHECK_STATUS(physiinter_clip_load_bvh(paths, b ? 2 : 1, o, &clip), PHYSIINTER_OK);
    CHECK(clip != NULL);
    return clip;
}

static float *positions_of(const physiinter_clip *clip, size_t *count) {
    size_t needed = 0, written = 0;
    float *p;
    CHECK_STATUS(physiinter_clip_positions(clip, NULL, 0, &needed), PHYSIINTER_OK);
    p = (float *)malloc(needed * sizeof(float));
    if (!p) exit(2);
    CHECK_STATUS(physiinter_clip_positions(clip, p, needed, &written), PHYSIINTER_OK);
    CHECK(written == needed);
    *count = needed;
    return p;
}

static float dist3(const float *a, const float *b) {
    float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrtf(dx * dx + dy * dy + dz * dz);
}

struct thread_job {
    const physiinter_clip *clip;
    const float *expect;
    size_t n;
    int ok;
};

static void *thread_positions(void *arg) {
    struct thread_job *job = (struct thread_job *)arg;
    float *p = (float *)malloc(job->n * sizeof(float));
    size_t w = 0;
    int k;
    job->ok = 0;
    if (!p) return NULL;
    for (k = 0; k < 3; k++) {
        if (physiinter_clip_positions(job->clip, p, job->n, &w) != PHYSIINTER_OK) break;
        if (w != job->n || memcmp(p, job->expect, job->n * sizeof(float)) != 0) break;
        if (k == 2) job->ok = 1;
    }
    free(p);
    return NULL;
}

static void test_clip_two_person(void) {
    const physiinter_clip *clip = load2("20_02.bvh", "21_02.bvh", NULL);
    uint32_t persons = 0, frames = 0;
    float fps = 0.0f;
    size_t np = 0, nq = 0, written = 0, i;
    float *pos, *rot;
    int p, f, j;
    if (!clip) return;

    CHECK_STATUS(physiinter_clip_persons(clip, &persons), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_clip_frames(clip, &frames), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_clip_fps(clip, &fps), PHYSIINTER_OK);
    CHECK(persons == 2);
    CHECK(fabsf(fps - 30.0f) < 1e-4f);
    /* 229 captured frames at 120 fps (the T-pose frame dropped) = 1.9 s -> about 57 at 30 fps */
    CHECK(frames >= 55 && frames <= 59);

    pos = positions_of(clip, &np);
    CHECK(np == (size_t)persons * frames * PHYSIINTER_NUM_JOINTS * 3);

    /* the size query and a one-short buffer write nothing */
    {
        float *shorter = (float *)malloc(np * sizeof(float));
        size_t w = 4242;
        if (!shorter) exit(2);
        for (i = 0; i < np; i++) shorter[i] = -7.0f;
        CHECK_STATUS(physiinter_clip_positions(clip, shorter, np - 1, &w),
                     PHYSIINTER_BUFFER_TOO_SMALL);
        CHECK(w == 4242);
        for (i = 0; i < np; i++)
            if (shorter[i] != -7.0f) break;
        CHECK(i == np);
        CHECK_STATUS(physiinter_clip_positions(clip, NULL, np, &w), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_positions(clip, shorter, np, NULL),
                     PHYSIINTER_NULL_ARGUMENT);
        CHECK(shorter[0] == -7.0f);
        free(shorter);
    }

    /* plausible, physical numbers: finite; pelvis 0.7-1.1 m up; feet on the calibrated floor;
     * bone lengths constant over time (positions are FK of one skeleton); arms linked */
    {
        int finite = 1, bones_ok = 1;
        float min_y = 1e9f, max_link = 0.0f;
        for (i = 0; i < np; i++)
            if (!isfinite(pos[i])) finite = 0;
        CHECK(finite);
        for (p = 0; p < (int)persons; p++) {
            for (f = 0; f < (int)frames; f++) {
                const float *fr = pos + ((size_t)p * frames + f) * PHYSIINTER_NUM_JOINTS * 3;
                const float *fr0 = pos + ((size_t)p * frames) * PHYSIINTER_NUM_JOINTS * 3;
                CHECK(fr[1] > 0.6f && fr[1] < 1.2f);
                for (j = 0; j < PHYSIINTER_NUM_JOINTS; j++) {
                    if (fr[3 * j + 1] < min_y) min_y = fr[3 * j + 1];
                    if (PARENTS[j] >= 0) {
                        float l = dist3(fr + 3 * j, fr + 3 * PARENTS[j]);
                        float l0 = dist3(fr0 + 3 * j, fr0 + 3 * PARENTS[j]);
                        if (fabsf(l - l0) > 1e-4f || l < 0.03f || l > 0.5f) bones_ok = 0;
                    }
                }
            }
        }
        CHECK(bones_ok);
        CHECK(min_y > -0.05f && min_y < 0.05f);
        /* 20_02/21_02: the two people walk arm in arm; some hand of A stays near some hand
         * of B in every frame (0.15 m in the source data; allow for retargeting) */
        for (f = 0; f < (int)frames; f++) {
            const float *a = pos + ((size_t)0 * frames + f) * PHYSIINTER_NUM_JOINTS * 3;
            const float *b = pos + ((size_t)1 * frames + f) * PHYSIINTER_NUM_JOINTS * 3;
            float best = 1e9f, d;
            int ha, hb;
            for (ha = 22; ha <= 23; ha++)
                for (hb = 22; hb <= 23; hb++) {
                    d = dist3(a + 3 * ha, b + 3 * hb);
                    if (d < best) best = d;
                }
            if (best > max_link) max_link = best;
        }
        CHECK(max_link < 0.35f);
    }

    /* rotations: unit quaternions (x, y, z, w); hands identity */
    CHECK_STATUS(physiinter_clip_rotations(clip, NULL, 0, &nq), PHYSIINTER_OK);
    CHECK(nq == (size_t)persons * frames * PHYSIINTER_NUM_JOINTS * 4);
    rot = (float *)malloc(nq * sizeof(float));
    if (!rot) exit(2);
    {
        size_t w = 1;
        rot[0] = 9.0f;
        CHECK_STATUS(physiinter_clip_rotations(clip, rot, nq - 4, &w),
                     PHYSIINTER_BUFFER_TOO_SMALL);
        CHECK(w == 1 && rot[0] == 9.0f);
    }
    CHECK_STATUS(physiinter_clip_rotations(clip, rot, nq, &written), PHYSIINTER_OK);
    CHECK(written == nq);
    {
        int unit = 1, hands = 1, moving = 0;
        for (i = 0; i < nq; i += 4) {
            float n2 = rot[i] * rot[i] + rot[i + 1] * rot[i + 1] + rot[i + 2] * rot[i + 2] +
                       rot[i + 3] * rot[i + 3];
            size_t joint = (i / 4) % PHYSIINTER_NUM_JOINTS;
            if (fabsf(n2 - 1.0f) > 1e-4f) unit = 0;
            if (joint >= 22 &&
                !(rot[i] == 0.0f && rot[i + 1] == 0.0f && rot[i + 2] == 0.0f && rot[i + 3] == 1.0f))
                hands = 0;
            if (joint == 4 && fabsf(rot[i + 3]) < 0.999f) moving = 1; /* a bent knee somewhere */
        }
        CHECK(unit);
        CHECK(hands);
        CHECK(moving);
    }

    /* the shared handle is read from several threads at once */
    {
        pthread_t th[4];
        struct thread_job jobs[4];
        int k;
        for (k = 0; k < 4; k++) {
            jobs[k].clip = clip;
            jobs[k].expect = pos;
            jobs[k].n = np;
            jobs[k].ok = 0;
            CHECK(pthread_create(&th[k], NULL, thread_positions, &jobs[k]) == 0);
        }
        for (k = 0; k < 4; k++) {
            CHECK(pthread_join(th[k], NULL) == 0);
            CHECK(jobs[k].ok == 1);
        }
    }

    /* save as BVH and load it back: same positions (< 1 mm mean) */
    {
        char prefix[1200], f0[1300], f1[1300];
        const char *paths[2];
        const physiinter_clip *back = NULL;
        physiinter_bvh_options o;
        size_t nfiles = 0, nb = 0;
        float *pb;
        uint32_t bframes = 0, bpersons = 0;
        double sum = 0.0;
        float maxe = 0.0f;
        path_of(prefix, sizeof prefix, tmp_dir, "roundtrip");
        CHECK_STATUS(physiinter_clip_save_bvh(clip, prefix, &nfiles), PHYSIINTER_OK);
        CHECK(nfiles == 2);
        CHECK_STATUS(physiinter_clip_save_bvh(clip, prefix, NULL), PHYSIINTER_OK);
        snprintf(f0, sizeof f0, "%s_0.bvh", prefix);
        snprintf(f1, sizeof f1, "%s_1.bvh", prefix);
        CHECK(access(f0, R_OK) == 0 && access(f1, R_OK) == 0);
        paths[0] = f0;
        paths[1] = f1;
        CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
        o.target_fps = 0.0f;      /* keep the file's 30 fps */
        o.calibrate_floor = 0;    /* keep heights as written */
        CHECK_STATUS(physiinter_clip_load_bvh(paths, 2, &o, &back), PHYSIINTER_OK);
        if (back) {
            CHECK_STATUS(physiinter_clip_frames(back, &bframes), PHYSIINTER_OK);
            CHECK_STATUS(physiinter_clip_persons(back, &bpersons), PHYSIINTER_OK);
            CHECK(bframes == frames && bpersons == persons);
            pb = positions_of(back, &nb);
            CHECK(nb == np);
            if (nb == np) {
                for (i = 0; i < np; i += 3) {
                    float e = dist3(pos + i, pb + i);
                    sum += e;
                    if (e > maxe) maxe = e;
                }
                CHECK(sum / (double)(np / 3) < 0.001);
                CHECK(maxe < 0.01f);
            }
            free(pb);
            physiinter_clip_free(back);
        }
        remove(f0);
        remove(f1);
        /* a directory that does not exist */
        path_of(prefix, sizeof prefix, tmp_dir, "no/such/dir/x");
        nfiles = 99;
        CHECK_STATUS(physiinter_clip_save_bvh(clip, prefix, &nfiles), PHYSIINTER_IO_ERROR);
        CHECK(nfiles == 99);
        CHECK_STATUS(physiinter_clip_save_bvh(clip, NULL, &nfiles), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_save_bvh(clip, "", &nfiles), PHYSIINTER_INVALID_ARGUMENT);
        CHECK_STATUS(physiinter_clip_save_bvh(NULL, prefix, &nfiles), PHYSIINTER_NULL_ARGUMENT);
    }

    free(rot);
    free(pos);
    physiinter_clip_free(clip);
}

static void test_clip_options(void) {
    physiinter_bvh_options o;
    const physiinter_clip *clip;
    uint32_t frames = 0, persons = 0;
    float fps = 0.0f;

    /* keep the source rate */
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.target_fps = 0.0f;
    clip = load2("20_02.bvh", NULL, &o);
    if (clip) {
        CHECK_STATUS(physiinter_clip_fps(clip, &fps), PHYSIINTER_OK);
        CHECK_STATUS(physiinter_clip_frames(clip, &frames), PHYSIINTER_OK);
        CHECK_STATUS(physiinter_clip_persons(clip, &persons), PHYSIINTER_OK);
        CHECK(fabsf(fps - 120.0f) < 0.01f);
        CHECK(frames >= 228 && frames <= 230);
        CHECK(persons == 1);
        physiinter_clip_free(clip);
    }
    /* 18_01's header claims 30 fps but it is 120 fps: override, then resample to 30 */
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.fps_override = 120.0f;
    clip = load2("18_01.bvh", NULL, &o);
    if (clip) {
        uint32_t f30 = 0;
        CHECK_STATUS(physiinter_clip_fps(clip, &fps), PHYSIINTER_OK);
        CHECK_STATUS(physiinter_clip_frames(clip, &f30), PHYSIINTER_OK);
        CHECK(fabsf(fps - 30.0f) < 1e-4f);
        physiinter_clip_free(clip);
        /* without the override the same file is 4x longer in time -> ~4x the frames at 30 */
        CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
        clip = load2("18_01.bvh", NULL, &o);
        if (clip) {
            CHECK_STATUS(physiinter_clip_frames(clip, &frames), PHYSIINTER_OK);
            CHECK(frames > 3 * f30 && frames < 5 * f30);
            physiinter_clip_free(clip);
        }
    }
}

static physiinter_status load_one(const char *path, const physiinter_bvh_options *o,
                                  const physiinter_clip **out) {
    const char *paths[1];
    paths[0] = path;
    return physiinter_clip_load_bvh(paths, 1, o, out);
}

static void test_clip_errors(void) {
    const physiinter_clip *sentinel = (const physiinter_clip *)(uintptr_t)0x1234;
    const physiinter_clip *clip = sentinel;
    char good[1200], bad[1200], msg[512];
    const char *paths[2];
    physiinter_bvh_options o;
    uint32_t u = 55;
    float fv = 5.5f;
    size_t n = 66;

    path_of(good, sizeof good, data_dir, "20_02.bvh");

    /* NULLs and counts */
    paths[0] = good;
    paths[1] = NULL;
    CHECK_STATUS(physiinter_clip_load_bvh(NULL, 1, NULL, &clip), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_clip_load_bvh(paths, 1, NULL, NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_clip_load_bvh(paths, 2, NULL, &clip), PHYSIINTER_NULL_ARGUMENT);
    last_error(msg, sizeof msg);
    CHECK(strstr(msg, "paths[1]") != NULL);
    CHECK_STATUS(physiinter_clip_load_bvh(paths, 0, NULL, &clip), PHYSIINTER_INVALID_ARGUMENT);
    CHECK(clip == sentinel);

    /* files that do not exist, are empty, are not BVH, are truncated, hold NaN */
    path_of(bad, sizeof bad, tmp_dir, "does_not_exist.bvh");
    CHECK_STATUS(load_one(bad, NULL, &clip), PHYSIINTER_IO_ERROR);
    last_error(msg, sizeof msg);
    CHECK(strstr(msg, "does_not_exist.bvh") != NULL);
    CHECK_STATUS(load_one(tmp_dir, NULL, &clip), PHYSIINTER_IO_ERROR); /* a directory */
    CHECK_STATUS(load_one("", NULL, &clip), PHYSIINTER_INVALID_ARGUMENT);

    path_of(bad, sizeof bad, tmp_dir, "empty.bvh");
    write_file(bad, "", 0);
    CHECK_STATUS(load_one(bad, NULL, &clip), PHYSIINTER_PARSE_ERROR);

    path_of(bad, sizeof bad, tmp_dir, "garbage.bvh");
    {
        char junk[4096];
        size_t i;
        for (i = 0; i < sizeof junk; i++) junk[i] = (char)((i * 7919u + 13u) & 0xFF);
        write_file(bad, junk, sizeof junk);
    }
    CHECK_STATUS(load_one(bad, NULL, &clip), PHYSIINTER_PARSE_ERROR);

    path_of(bad, sizeof bad, tmp_dir, "text.bvh");
    write_file(bad, "hello, this is not a BVH file\n", 30);
    CHECK_STATUS(load_one(bad, NULL, &clip), PHYSIINTER_PARSE_ERROR);
    last_error(msg, sizeof msg);
    CHECK(strstr(msg, "text.bvh") != NULL);

    { /* a real file cut in the middle of its motion data, and one cut in its hierarchy */
        FILE *f = fopen(good, "rb");
        char *buf = (char *)malloc(200000);
        size_t len;
        if (!f || !buf) exit(2);
        len = fread(buf, 1, 200000, f);
        fclose(f);
        path_of(bad, sizeof bad, tmp_dir, "truncated.bvh");
        write_file(bad, buf, len / 2);
        CHECK_STATUS(load_one(bad, NULL, &clip), PHYSIINTER_PARSE_ERROR);
        write_file(bad, buf, 1500);
        CHECK_STATUS(load_one(bad, NULL, &clip), PHYSIINTER_PARSE_ERROR);
        { /* NaN in the motion: replace the last number of the file */
            char *motion = strstr(buf, "MOTION");
            char *end = buf + len;
            while (end > motion && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ')) end--;
            while (end > motion && end[-1] != ' ' && end[-1] != '\t') end--;
            path_of(bad, sizeof bad, tmp_dir, "nan.bvh");
            {
                FILE *g = fopen(bad, "wb");
                if (!g) exit(2);
                fwrite(buf, 1, (size_t)(end - buf), g);
                fputs("nan\n", g);
                fclose(g);
            }
            {
                physiinter_status st = load_one(bad, NULL, &clip);
                CHECK(st == PHYSIINTER_PARSE_ERROR || st == PHYSIINTER_NON_FINITE);
            }
        }
        free(buf);
    }
    CHECK(clip == sentinel);

    /* options */
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.struct_size = 0;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_STRUCT_SIZE);
    o.struct_size = 1u << 30;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_STRUCT_SIZE);
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.target_fps = -30.0f;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_ARGUMENT);
    o.target_fps = NAN;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_ARGUMENT);
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.fps_override = INFINITY;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_ARGUMENT);
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.calibrate_floor = 2;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_ARGUMENT);
    CHECK_STATUS(physiinter_bvh_options_default(&o), PHYSIINTER_OK);
    o.reserved[1] = 1;
    CHECK_STATUS(load_one(good, &o, &clip), PHYSIINTER_INVALID_ARGUMENT);
    CHECK(clip == sentinel);

    /* getters: NULL handle, NULL out, and a pointer that is not a clip */
    {
        uint64_t not_a_clip[8] = {0, 1, 2, 3, 4, 5, 6, 7};
        const physiinter_clip *fake = (const physiinter_clip *)(void *)not_a_clip;
        float fbuf[8];
        CHECK_STATUS(physiinter_clip_persons(NULL, &u), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_frames(NULL, &u), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_fps(NULL, &fv), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_positions(NULL, fbuf, 8, &n), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_rotations(NULL, fbuf, 8, &n), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_persons(fake, &u), PHYSIINTER_INVALID_HANDLE);
        CHECK_STATUS(physiinter_clip_frames(fake, &u), PHYSIINTER_INVALID_HANDLE);
        CHECK_STATUS(physiinter_clip_fps(fake, &fv), PHYSIINTER_INVALID_HANDLE);
        CHECK_STATUS(physiinter_clip_positions(fake, fbuf, 8, &n), PHYSIINTER_INVALID_HANDLE);
        CHECK_STATUS(physiinter_clip_rotations(fake, fbuf, 8, &n), PHYSIINTER_INVALID_HANDLE);
        CHECK_STATUS(physiinter_clip_save_bvh(fake, "x", NULL), PHYSIINTER_INVALID_HANDLE);
        physiinter_clip_free(fake); /* not a clip: ignored */
        CHECK(not_a_clip[0] == 0 && not_a_clip[7] == 7);
        CHECK(u == 55 && fv == 5.5f && n == 66);
    }
    clip = NULL;
    CHECK_STATUS(load_one(good, NULL, &clip), PHYSIINTER_OK);
    if (clip) {
        CHECK_STATUS(physiinter_clip_persons(clip, NULL), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_frames(clip, NULL), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_fps(clip, NULL), PHYSIINTER_NULL_ARGUMENT);
        CHECK_STATUS(physiinter_clip_rotations(clip, NULL, 0, NULL), PHYSIINTER_NULL_ARGUMENT);
        physiinter_clip_free(clip);
    }
    physiinter_clip_free(NULL);
}

int main(int argc, char **argv) {
    const char *dir = argc > 1 ? argv[1] : "../shared/data/cmu";
    const char *tmp = getenv("TMPDIR");
    char templ[1024];
#if defined(__SANITIZE_ADDRESS__)
    printf("test_abi: built with AddressSanitizer\n");
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
    printf("test_abi: built with AddressSanitizer\n");
#endif
#endif
    snprintf(data_dir, sizeof data_dir, "%s", dir);
    snprintf(templ, sizeof templ, "%s/physiinter_test_abi_XXXXXX", tmp ? tmp : "/tmp");
    if (!mkdtemp(templ)) {
        perror("mkdtemp");
        return 2;
    }
    snprintf(tmp_dir, sizeof tmp_dir, "%s", templ);

    test_versions();
    test_status_messages();
    test_last_error();
    test_options();
    test_clip_two_person();
    test_clip_options();
    test_clip_errors();

    {
        const char *names[] = {"empty.bvh", "garbage.bvh", "text.bvh", "truncated.bvh",
                               "nan.bvh"};
        char p[1200];
        size_t i;
        for (i = 0; i < sizeof names / sizeof names[0]; i++) {
            path_of(p, sizeof p, tmp_dir, names[i]);
            remove(p);
        }
        rmdir(tmp_dir);
    }
    printf("test_abi: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}

/* C ABI test for the metrics exports: physiinter_clip_metrics (growable out-struct) and
 * physiinter_clip_tracking_error, on real CMU clips, including the error paths. Run by
 * tests/c/run.sh (strict warnings, valgrind, ASan/UBSan). argv[1]: the CMU data directory. */
#include "physiinter.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

static const physiinter_clip *load(const char *dir, const char *a, const char *b) {
    char pa[1024], pb[1024];
    const char *paths[2];
    const physiinter_clip *clip = NULL;
    snprintf(pa, sizeof pa, "%s/%s", dir, a);
    paths[0] = pa;
    if (b) {
        snprintf(pb, sizeof pb, "%s/%s", dir, b);
        paths[1] = pb;
    }
    CHECK_STATUS(physiinter_clip_load_bvh(paths, b ? 2 : 1, NULL, &clip), PHYSIINTER_OK);
    CHECK(clip != NULL);
    return clip;
}

static int finite_nonneg(float v) { return isfinite(v) && v >= 0.0f; }

static void check_sane(const physiinter_metrics *m) {
    CHECK(m->struct_size == sizeof(physiinter_metrics));
    CHECK(m->frames > 0 && fabsf(m->fps - 30.0f) < 1e-3f);
    CHECK(finite_nonneg(m->penetration_mm) && finite_nonneg(m->float_mm));
    CHECK(fabsf(m->foot_contact_mm - (m->penetration_mm + m->float_mm)) < 1e-3f);
    CHECK(finite_nonneg(m->skate_cm_s) && finite_nonneg(m->pfc) && finite_nonneg(m->jerk_m_s3));
    CHECK(finite_nonneg(m->interpenetration_cm3));
    CHECK(m->mpjpe_pos_rot_mm >= 0.0f && m->mpjpe_pos_rot_mm < 1.0f);
    CHECK(m->float_mm < 100.0f && m->penetration_mm < 20.0f);
}

int main(int argc, char **argv) {
    const char *dir = argc > 1 ? argv[1] : "../shared/data/cmu";
    const physiinter_clip *pair = load(dir, "22_04.bvh", "23_04.bvh");
    const physiinter_clip *apart = load(dir, "22_25.bvh", "23_25.bvh");
    const physiinter_clip *single = load(dir, "131_01.bvh", NULL);
    physiinter_metrics m, m2, old;
    float err = -1.0f;
    size_t old_size = offsetof(physiinter_metrics, skate_cm_s);
    unsigned char *tail;
    size_t i;
    int untouched = 1;

    /* Two persons, one hand on the other's shoulder: the bodies overlap. */
    memset(&m, 0, sizeof m);
    m.struct_size = (uint32_t)sizeof m;
    CHECK_STATUS(physiinter_clip_metrics(pair, &m), PHYSIINTER_OK);
    check_sane(&m);
    CHECK(m.persons == 2 && m.has_interpenetration == 1 && m.interpenetration_cm3 > 1.0f);
    /* Two persons always at least 1.3 m apart: no overlap at all. */
    memset(&m2, 0, sizeof m2);
    m2.struct_size = (uint32_t)sizeof m2;
    CHECK_STATUS(physiinter_clip_metrics(apart, &m2), PHYSIINTER_OK);
    check_sane(&m2);
    CHECK(m2.has_interpenetration == 1 && m2.interpenetration_cm3 == 0.0f);
    /* One person: interpenetration undefined. */
    memset(&m2, 0xAB, sizeof m2);
    m2.struct_size = (uint32_t)sizeof m2;
    CHECK_STATUS(physiinter_clip_metrics(single, &m2), PHYSIINTER_OK);
    check_sane(&m2);
    CHECK(m2.persons == 1 && m2.has_interpenetration == 0 && m2.interpenetration_cm3 == 0.0f);
    CHECK(m2.reserved[0] == 0 && m2.reserved[1] == 0 && m2.reserved[2] == 0);

    /* An older caller whose struct ends before skate_cm_s: only its fields are filled. */
    memset(&old, 0xCD, sizeof old);
    old.struct_size = (uint32_t)old_size;
    CHECK_STATUS(physiinter_clip_metrics(pair, &old), PHYSIINTER_OK);
    CHECK(old.struct_size == old_size);
    CHECK(old.persons == m.persons && old.frames == m.frames);
    CHECK(old.penetration_mm == m.penetration_mm && old.foot_contact_mm == m.foot_contact_mm);
    tail = (unsigned char *)&old + old_size;
    for (i = 0; i < sizeof old - old_size; i++) untouched &= tail[i] == 0xCD;
    CHECK(untouched);

    /* Errors: NULL arguments and a bad struct_size; the out-struct stays untouched. */
    memset(&m2, 0x11, sizeof m2);
    m2.struct_size = 0;
    CHECK_STATUS(physiinter_clip_metrics(pair, &m2), PHYSIINTER_INVALID_STRUCT_SIZE);
    CHECK(m2.struct_size == 0 && m2.persons == 0x11111111u);
    m2.struct_size = (uint32_t)sizeof m2;
    CHECK_STATUS(physiinter_clip_metrics(NULL, &m2), PHYSIINTER_NULL_ARGUMENT);
    CHECK(m2.persons == 0x11111111u);
    CHECK_STATUS(physiinter_clip_metrics(pair, NULL), PHYSIINTER_NULL_ARGUMENT);
    CHECK_STATUS(physiinter_clip_metrics((const physiinter_clip *)&m2, &m2),
                 PHYSIINTER_INVALID_HANDLE);

    /* Tracking error: a clip against itself is 0; different shapes are rejected. */
    CHECK_STATUS(physiinter_clip_tracking_error(pair, pair, &err), PHYSIINTER_OK);
    CHECK(err == 0.0f);
    err = -1.0f;
    CHECK_STATUS(physiinter_clip_tracking_error(pair, single, &err), PHYSIINTER_INVALID_ARGUMENT);
    CHECK(err == -1.0f);
    CHECK_STATUS(physiinter_clip_tracking_error(pair, pair, NULL), PHYSIINTER_NULL_ARGUMENT);

    physiinter_clip_free(pair);
    physiinter_clip_free(apart);
    physiinter_clip_free(single);
    printf("test_metrics: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}

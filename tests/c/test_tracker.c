/* C ABI test for the tracker exports: the config struct and its default (every field, the
 * newer ones included, and an older caller's smaller struct), the body model and
 * tracker handles, reset / step (rotation- and position-based) / state get+set / status, every
 * bad-input path (status, message, and the world left exactly as before), a standing run,
 * determinism, rollback, a teleport recovery, and physiinter_map_clip on a CMU pair. Run by
 * tests/c/run.sh (strict warnings, valgrind, ASan/UBSan). argv[1]: the CMU data directory. */
#include "physiinter.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

#define NJ PHYSIINTER_NUM_JOINTS
#define POS (NJ * 3)
#define ROT (NJ * 4)
#define AG 2
#define HEAD 15
#define DT (1.0f / 60.0f)

#define CHECK_ERR(expr, status, needle)                                                    \
    do {                                                                                   \
        CHECK_STATUS(expr, status);                                                        \
        CHECK(last_error_has(needle));                                                     \
    } while (0)

typedef struct {
    float root[3 * AG];
    float local[ROT * AG];
    float joints[POS * AG];
    float pos[POS * AG];
    float out_local[ROT * AG];
    float vel[3 * AG];
} bufs;

static void set_identity(float *q, size_t n_quats) {
    size_t i;
    for (i = 0; i < n_quats; i++) {
        q[4 * i] = q[4 * i + 1] = q[4 * i + 2] = 0.0f;
        q[4 * i + 3] = 1.0f;
    }
}

/* Rest pose for every agent, pelvis at (2a, h, 0). */
static void rest_targets(bufs *b, float h) {
    int a;
    for (a = 0; a < AG; a++) {
        b->root[3 * a] = 2.0f * (float)a;
        b->root[3 * a + 1] = h;
        b->root[3 * a + 2] = 0.0f;
    }
    set_identity(b->local, (size_t)NJ * AG);
}

/* A moving pose: knees and elbows bending with phase t (a real motion for determinism). */
static void bent_targets(bufs *b, float h, float t) {
    static const int bend[] = {4, 5, 18, 19, 16, 17};
    int a, k;
    rest_targets(b, h);
    for (a = 0; a < AG; a++) {
        for (k = 0; k < 6; k++) {
            float ang = 0.4f * sinf(3.0f * t + (float)k + (float)a);
            float *q = &b->local[a * ROT + 4 * bend[k]];
            q[0] = sinf(ang / 2.0f);
            q[3] = cosf(ang / 2.0f);
        }
    }
}

static physiinter_status step_rot(physiinter_tracker *t, bufs *b, float dt) {
    return physiinter_tracker_step_rotations(t, b->root, 3 * AG, b->local, ROT * AG, dt, b->pos,
                                             POS * AG, b->out_local, ROT * AG, b->vel, 3 * AG);
}

static float *state_of(physiinter_tracker *t, size_t *n) {
    float *s;
    size_t w = 0;
    CHECK_STATUS(physiinter_tracker_state_size(t, n), PHYSIINTER_OK);
    s = (float *)calloc(*n, sizeof(float));
    CHECK_STATUS(physiinter_tracker_get_state(t, s, *n, &w), PHYSIINTER_OK);
    CHECK(w == *n);
    return s;
}

/* The tracker's state equals `before` bit for bit, and the outputs were not written. */
static int unchanged(physiinter_tracker *t, const float *before, size_t n, const bufs *b,
                     const bufs *b_before) {
    size_t m = 0;
    float *now = state_of(t, &m);
    int same = m == n && memcmp(now, before, n * sizeof(float)) == 0;
    same = same && memcmp(b->pos, b_before->pos, sizeof b->pos) == 0 &&
           memcmp(b->out_local, b_before->out_local, sizeof b->out_local) == 0 &&
           memcmp(b->vel, b_before->vel, sizeof b->vel) == 0;
    free(now);
    return same;
}

/* Size of physiinter_tracker_config before the fields from `part_assist` on were added. */
#define OLD_CONFIG_SIZE 280u

/* `*old` = `c` as a caller built against the first layout passes it: struct_size = the old
 * size, and after it in memory bytes that are invalid as newer fields (NaN, 0 passes, 7,
 * nonzero reserved2), which the library must not read. */
static void old_layout_config(const physiinter_tracker_config *c, physiinter_tracker_config *old) {
    *old = *c;
    old->struct_size = OLD_CONFIG_SIZE;
    old->foot_lock_speed = NAN;
    old->ground_lift = 1.0f;
    old->solver_pgs_iterations = 0;
    old->output_from_positions = 7;
    old->reserved2[0] = 1;
}

static void test_config(void) {
    physiinter_tracker_config c, c2;
    const physiinter_body_model *m = NULL;
    int j;
    memset(&c, 0, sizeof c);
    CHECK_STATUS(physiinter_tracker_config_default(&c), PHYSIINTER_OK);
    CHECK(c.struct_size == sizeof c);
    CHECK(physiinter_tracker_config_size() == sizeof c);
    CHECK(physiinter_agent_status_size() == sizeof(physiinter_agent_status));
    CHECK(c.physics_hz >= 10.0f && c.physics_hz <= 2000.0f);
    CHECK(c.solver_iterations >= 1 && c.body_mass > 10.0f && c.gravity > 9.0f);
    CHECK(c.root_max_up > 0.0f && c.root_max_up < 1.0f);
    CHECK(c.fail_mean_error > 0.0f && c.velocity_feedforward <= 1);
    CHECK(c.joint_kp[0] == 0.0f);
    for (j = 1; j < NJ; j++) CHECK(c.joint_kp[j] > 0.0f && c.joint_kd[j] > 0.0f);
    CHECK(c.reserved[0] == 0 && c.reserved[1] == 0 && c.reserved[2] == 0);
    /* the newer fields (after `reserved`): within the ranges the library validates */
    CHECK(offsetof(physiinter_tracker_config, part_assist) == OLD_CONFIG_SIZE);
    CHECK(c.part_assist >= 0.0f && c.part_assist <= 1.0f && c.part_vertical >= 0.0f && c.part_vertical <= 1.0f);
    CHECK(c.foot_assist_gain >= 0.0f && c.contact_margin >= 0.0f && c.contact_margin <= 1.0f);
    CHECK(c.ground_lift >= -0.05f && c.ground_lift <= 0.05f);
    CHECK(c.ground_contact_hz >= 1.0f && c.body_contact_hz >= 1.0f);
    CHECK(c.clip_smoothing_frames >= 0.0f && c.clip_smoothing_frames <= 30.0f);
    CHECK(c.foot_lock_speed > 0.0f && c.foot_lock_height > 0.0f && c.foot_lock_blend_frames >= 0.0f);
    CHECK(c.solver_pgs_iterations >= 1 && c.solver_pgs_iterations <= 64);
    CHECK(c.output_from_positions <= 1);
    CHECK(c.reserved2[0] == 0 && c.reserved2[1] == 0 && c.reserved2[2] == 0);
    CHECK_ERR((physiinter_tracker_config_default)(NULL), PHYSIINTER_NULL_ARGUMENT, "out");
    CHECK_ERR(physiinter_tracker_config_default_sized(NULL, sizeof c), PHYSIINTER_NULL_ARGUMENT, "out");
    /* The default struct is accepted as is (round trip through the Rust config). */
    CHECK_STATUS(physiinter_body_model_new(&c, &m), PHYSIINTER_OK);
    CHECK(m != NULL);
    physiinter_body_model_free(m);
    CHECK_STATUS(physiinter_body_model_new(NULL, &m), PHYSIINTER_OK);
    physiinter_body_model_free(m);
    /* Each bad value names its field; the out-parameter is untouched. */
    m = (const physiinter_body_model *)&c2;
    c2 = c;
    c2.struct_size = 0;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_STRUCT_SIZE, "struct_size");
    c2 = c;
    c2.struct_size = 7;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_STRUCT_SIZE, "struct_size");
    c2 = c;
    c2.root_max_up = 1.5f;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "root_max_up");
    c2 = c;
    c2.physics_hz = NAN;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_NON_FINITE, "physics_hz");
    c2 = c;
    c2.solver_iterations = 0;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "solver_iterations");
    c2 = c;
    c2.joint_kd[7] = -1.0f;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "gains[7].kd");
    c2 = c;
    c2.velocity_feedforward = 2;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "velocity_feedforward");
    c2 = c;
    c2.reserved[1] = 1;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "reserved");
    /* the newer fields: each bad value names its field */
    c2 = c;
    c2.foot_lock_speed = NAN;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_NON_FINITE, "foot_lock_speed");
    c2 = c;
    c2.clip_smoothing_frames = INFINITY;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_NON_FINITE, "clip_smoothing_frames");
    c2 = c;
    c2.part_assist = 1.5f;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "part_assist");
    c2 = c;
    c2.ground_lift = 0.2f;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "ground_lift");
    c2 = c;
    c2.ground_contact_hz = 0.0f;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "ground_contact_hz");
    c2 = c;
    c2.foot_lock_blend_frames = -1.0f;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "foot_lock_blend_frames");
    c2 = c;
    c2.solver_pgs_iterations = 0;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "solver_pgs_iterations");
    c2 = c;
    c2.output_from_positions = 2;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "output_from_positions");
    c2 = c;
    c2.reserved2[2] = 1;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_ARGUMENT, "reserved2");
    /* a size that ends inside a newer field is refused */
    c2 = c;
    c2.struct_size = OLD_CONFIG_SIZE + 2;
    CHECK_ERR(physiinter_body_model_new(&c2, &m), PHYSIINTER_INVALID_STRUCT_SIZE, "struct_size");
    CHECK(m == (const physiinter_body_model *)&c2);
    /* An older caller's struct (the layout that ended at `reserved`): accepted, and the bytes
     * after it are not read (they hold values that would be refused). */
    old_layout_config(&c, &c2);
    CHECK_STATUS(physiinter_body_model_new(&c2, &m), PHYSIINTER_OK);
    CHECK(m != (const physiinter_body_model *)&c2);
    physiinter_body_model_free(m);
    CHECK_ERR(physiinter_body_model_new(&c, NULL), PHYSIINTER_NULL_ARGUMENT, "out_model");
    physiinter_body_model_free(NULL);
}

/* Pelvis height of the rest pose standing on the ground: reset at y = 0 lifts the body onto
 * the ground; one 1 ms tick (too short to move it) reads it back. */
static float standing_height(physiinter_tracker *t) {
    bufs b;
    rest_targets(&b, 0.0f);
    CHECK_STATUS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT, NULL, 0), PHYSIINTER_OK);
    b.root[1] = 0.88f; /* near enough (well within the failure rule) for one 1 ms tick */
    CHECK_STATUS(physiinter_tracker_step_rotations(t, b.root, 3, b.local, ROT, 0.001f, b.pos, POS,
                                                   b.out_local, ROT, b.vel, 3),
                 PHYSIINTER_OK);
    return b.pos[1];
}

/* The newer per-tick fields reach the simulation: a raised ground lifts the standing body by
 * as much, and output_from_positions = 0 changes the output pose of a moving body. */
static void test_newer_fields(const physiinter_body_model *model, float h) {
    physiinter_tracker_config c;
    physiinter_tracker *t = NULL, *t0 = NULL;
    bufs b, b0;
    float lifted;
    int i, differs = 0;
    physiinter_tracker_config_default(&c);
    c.ground_lift += 0.03f;
    CHECK_STATUS(physiinter_tracker_new(model, &c, 1, &t), PHYSIINTER_OK);
    lifted = standing_height(t);
    physiinter_tracker_free(t);
    printf("   ground_lift +0.03 m: standing pelvis %.4f m -> %.4f m\n", (double)h, (double)lifted);
    CHECK(fabsf((lifted - h) - 0.03f) < 0.005f);

    physiinter_tracker_config_default(&c);
    CHECK(c.output_from_positions == 1);
    c.output_from_positions = 0;
    t = NULL;
    CHECK_STATUS(physiinter_tracker_new(model, &c, AG, &t), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_tracker_new(model, NULL, AG, &t0), PHYSIINTER_OK);
    for (i = 0; i < 20; i++) {
        bent_targets(&b, h, (float)i * DT);
        bent_targets(&b0, h, (float)i * DT);
        CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
        CHECK_STATUS(step_rot(t0, &b0, DT), PHYSIINTER_OK);
    }
    differs = memcmp(b.out_local, b0.out_local, sizeof b.out_local) != 0;
    CHECK(differs);
    physiinter_tracker_free(t);
    physiinter_tracker_free(t0);
}

static void test_bad_input(const physiinter_body_model *model, float h) {
    physiinter_tracker *t = NULL, *t2 = (physiinter_tracker *)&h;
    physiinter_tracker_config c;
    physiinter_agent_status st;
    bufs b, b0;
    float *before, *bad_state, rv[3] = {0.0f, 0.0f, 0.0f};
    size_t n = 0, w = 0;
    uint32_t agents = 0;
    int i;

    physiinter_tracker_config_default(&c);
    CHECK_ERR(physiinter_tracker_new(NULL, NULL, AG, &t), PHYSIINTER_NULL_ARGUMENT, "model");
    CHECK_ERR(physiinter_tracker_new(model, NULL, 0, &t2), PHYSIINTER_INVALID_ARGUMENT, "agents");
    CHECK_ERR(physiinter_tracker_new(model, NULL, 17, &t2), PHYSIINTER_INVALID_ARGUMENT, "agents");
    CHECK_ERR(physiinter_tracker_new((const physiinter_body_model *)&c, NULL, AG, &t2),
              PHYSIINTER_INVALID_HANDLE, "physiinter_body_model");
    c.struct_size = 3;
    CHECK_ERR(physiinter_tracker_new(model, &c, AG, &t2), PHYSIINTER_INVALID_STRUCT_SIZE, "struct_size");
    physiinter_tracker_config_default(&c);
    c.foot_lock_height = NAN;
    CHECK_ERR(physiinter_tracker_new(model, &c, AG, &t2), PHYSIINTER_NON_FINITE, "foot_lock_height");
    c.foot_lock_height = 0.05f;
    c.output_from_positions = 2;
    CHECK_ERR(physiinter_tracker_new(model, &c, AG, &t2), PHYSIINTER_INVALID_ARGUMENT, "output_from_positions");
    CHECK(t2 == (physiinter_tracker *)&h);
    CHECK_ERR(physiinter_tracker_new(model, NULL, AG, NULL), PHYSIINTER_NULL_ARGUMENT, "out_tracker");
    CHECK_STATUS(physiinter_tracker_new(model, NULL, AG, &t), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_tracker_agents(t, &agents), PHYSIINTER_OK);
    CHECK(agents == AG);
    CHECK_ERR(physiinter_tracker_agents(t, NULL), PHYSIINTER_NULL_ARGUMENT, "out_agents");
    CHECK_ERR(physiinter_tracker_agents(NULL, &agents), PHYSIINTER_NULL_ARGUMENT, "tracker");
    CHECK_ERR(physiinter_tracker_agents((physiinter_tracker *)&c, &agents), PHYSIINTER_INVALID_HANDLE,
              "physiinter_tracker");

    /* A few real ticks so the state is not the initial one. */
    for (i = 0; i < 10; i++) {
        bent_targets(&b, h, (float)i * DT);
        CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
    }
    before = state_of(t, &n);
    CHECK(n > 100);
    for (i = 0; i < (int)n; i++) {
        if (!isfinite(before[i])) {
            CHECK(0);
            break;
        }
    }
    bent_targets(&b, h, 0.5f);
    memcpy(&b0, &b, sizeof b);

#define STEP_FAILS(expr, status, needle)                                                   \
    do {                                                                                   \
        CHECK_ERR(expr, status, needle);                                                   \
        CHECK(unchanged(t, before, n, &b, &b0));                                           \
    } while (0)

    /* dt */
    STEP_FAILS(step_rot(t, &b, 0.0f), PHYSIINTER_INVALID_ARGUMENT, "dt");
    STEP_FAILS(step_rot(t, &b, -DT), PHYSIINTER_INVALID_ARGUMENT, "dt");
    STEP_FAILS(step_rot(t, &b, 5.0f), PHYSIINTER_INVALID_ARGUMENT, "dt");
    STEP_FAILS(step_rot(t, &b, NAN), PHYSIINTER_NON_FINITE, "dt");
    STEP_FAILS(step_rot(t, &b, INFINITY), PHYSIINTER_NON_FINITE, "dt");
    /* wrong lengths, NULLs */
    STEP_FAILS(physiinter_tracker_step_rotations(t, b.root, 3, b.local, ROT * AG, DT, b.pos, POS * AG,
                                                 b.out_local, ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_INVALID_ARGUMENT, "`root` holds 3 floats, expected 6");
    STEP_FAILS(physiinter_tracker_step_rotations(t, b.root, 3 * AG, b.local, ROT * AG + 4, DT, b.pos,
                                                 POS * AG, b.out_local, ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_INVALID_ARGUMENT, "`local` holds 196 floats, expected 192");
    STEP_FAILS(physiinter_tracker_step_rotations(t, NULL, 3 * AG, b.local, ROT * AG, DT, b.pos, POS * AG,
                                                 b.out_local, ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_NULL_ARGUMENT, "root");
    STEP_FAILS(physiinter_tracker_step_rotations(t, b.root, 3 * AG, b.local, ROT * AG, DT, b.pos,
                                                 POS * AG - 1, b.out_local, ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_BUFFER_TOO_SMALL, "out_positions");
    STEP_FAILS(physiinter_tracker_step_rotations(t, b.root, 3 * AG, b.local, ROT * AG, DT, b.pos, POS * AG,
                                                 b.out_local, ROT * AG, NULL, 3 * AG),
               PHYSIINTER_NULL_ARGUMENT, "out_root_velocity");
    STEP_FAILS(physiinter_tracker_step_rotations(t, b.root, 3 * AG, b.local, ROT * AG, DT, b.pos, POS * AG,
                                                 b.pos + 24, ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_INVALID_ARGUMENT, "overlap");
    STEP_FAILS(physiinter_tracker_step_rotations(NULL, b.root, 3 * AG, b.local, ROT * AG, DT, b.pos,
                                                 POS * AG, b.out_local, ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_NULL_ARGUMENT, "tracker");
    /* NaN targets, zero quaternions, absurd coordinates (agent 1, so agent 0 was staged) */
    b.root[4] = NAN;
    STEP_FAILS(step_rot(t, &b, DT), PHYSIINTER_NON_FINITE, "agent 1");
    b.root[4] = 1e9f;
    STEP_FAILS(step_rot(t, &b, DT), PHYSIINTER_INVALID_ARGUMENT, "agent 1");
    b.root[4] = h;
    b.local[ROT + 4 * 7 + 2] = NAN;
    STEP_FAILS(step_rot(t, &b, DT), PHYSIINTER_NON_FINITE, "joint 7");
    b.local[ROT + 4 * 7 + 2] = b0.local[ROT + 4 * 7 + 2];
    memset(&b.local[ROT + 4 * 9], 0, 4 * sizeof(float));
    STEP_FAILS(step_rot(t, &b, DT), PHYSIINTER_INVALID_ARGUMENT, "zero length");
    memcpy(&b, &b0, sizeof b);
    /* position-based (targets: the joints of the last good tick) */
    memcpy(b.joints, b0.pos, sizeof b.joints);
    STEP_FAILS(physiinter_tracker_step_positions(t, b.joints, POS, DT, b.pos, POS * AG, b.out_local,
                                                 ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_INVALID_ARGUMENT, "expected 144");
    b.joints[POS + 5] = INFINITY;
    STEP_FAILS(physiinter_tracker_step_positions(t, b.joints, POS * AG, DT, b.pos, POS * AG, b.out_local,
                                                 ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_NON_FINITE, "agent 1");
    b.joints[POS + 5] = b0.pos[POS + 5];
    STEP_FAILS(physiinter_tracker_step_positions(t, b.joints, POS * AG, 0.0f, b.pos, POS * AG, b.out_local,
                                                 ROT * AG, b.vel, 3 * AG),
               PHYSIINTER_INVALID_ARGUMENT, "dt");
    memcpy(&b, &b0, sizeof b);
    /* reset */
    STEP_FAILS(physiinter_tracker_reset(t, 2, b.root, 3, b.local, ROT, NULL, 0), PHYSIINTER_INVALID_ARGUMENT,
               "agent 2 out of range");
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 2, b.local, ROT, NULL, 0), PHYSIINTER_INVALID_ARGUMENT,
               "`root` holds 2 floats, expected 3");
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT * AG, NULL, 0),
               PHYSIINTER_INVALID_ARGUMENT, "`local` holds 192 floats, expected 96");
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, NULL, ROT, NULL, 0), PHYSIINTER_NULL_ARGUMENT,
               "local");
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT, rv, 2), PHYSIINTER_INVALID_ARGUMENT,
               "root_velocity");
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT, NULL, 3), PHYSIINTER_NULL_ARGUMENT,
               "root_velocity");
    rv[0] = NAN;
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT, rv, 3), PHYSIINTER_NON_FINITE,
               "velocity");
    rv[0] = 500.0f;
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT, rv, 3), PHYSIINTER_INVALID_ARGUMENT,
               "velocity");
    b.root[1] = NAN;
    STEP_FAILS(physiinter_tracker_reset(t, 0, b.root, 3, b.local, ROT, NULL, 0), PHYSIINTER_NON_FINITE, "root");
    memcpy(&b, &b0, sizeof b);
    memset(&b.local[4 * 3], 0, 4 * sizeof(float));
    STEP_FAILS(physiinter_tracker_reset(t, 1, b.root, 3, b.local, ROT, NULL, 0), PHYSIINTER_INVALID_ARGUMENT,
               "zero length");
    memcpy(&b, &b0, sizeof b);
    /* state */
    bad_state = (float *)malloc(n * sizeof(float));
    memcpy(bad_state, before, n * sizeof(float));
    STEP_FAILS(physiinter_tracker_set_state(t, bad_state, n - 1), PHYSIINTER_INVALID_ARGUMENT, "expected");
    STEP_FAILS(physiinter_tracker_set_state(t, NULL, n), PHYSIINTER_NULL_ARGUMENT, "state");
    bad_state[n / 2] = NAN;
    STEP_FAILS(physiinter_tracker_set_state(t, bad_state, n), PHYSIINTER_NON_FINITE, "not finite");
    bad_state[n / 2] = before[n / 2];
    memset(&bad_state[4], 0, 4 * sizeof(float)); /* the first body's rotation */
    STEP_FAILS(physiinter_tracker_set_state(t, bad_state, n), PHYSIINTER_INVALID_ARGUMENT, "zero quaternion");
    w = 12345;
    STEP_FAILS(physiinter_tracker_get_state(t, bad_state, n - 1, &w), PHYSIINTER_BUFFER_TOO_SMALL, "buf");
    CHECK(w == 12345);
    STEP_FAILS(physiinter_tracker_get_state(t, bad_state, n, NULL), PHYSIINTER_NULL_ARGUMENT, "out_written");
    CHECK_STATUS(physiinter_tracker_get_state(t, NULL, 0, &w), PHYSIINTER_OK);
    CHECK(w == n);
    CHECK_ERR(physiinter_tracker_state_size(t, NULL), PHYSIINTER_NULL_ARGUMENT, "out_len");
    /* status */
    memset(&st, 0, sizeof st);
    st.struct_size = (uint32_t)sizeof st;
    STEP_FAILS(physiinter_tracker_status(t, 2, &st), PHYSIINTER_INVALID_ARGUMENT, "agent 2 out of range");
    st.struct_size = 0;
    STEP_FAILS(physiinter_tracker_status(t, 0, &st), PHYSIINTER_INVALID_STRUCT_SIZE, "struct_size");
    STEP_FAILS(physiinter_tracker_status(t, 0, NULL), PHYSIINTER_NULL_ARGUMENT, "out");
    /* an older caller's smaller struct: only its fields are filled */
    memset(&st, 0xAB, sizeof st);
    st.struct_size = (uint32_t)offsetof(physiinter_agent_status, steps);
    CHECK_STATUS(physiinter_tracker_status(t, 1, &st), PHYSIINTER_OK);
    CHECK(st.struct_size == offsetof(physiinter_agent_status, steps));
    CHECK(st.failures == 0 && st.failed == 0 && isfinite(st.mean_error_m));
    {
        unsigned char tail[sizeof st - offsetof(physiinter_agent_status, steps)];
        memset(tail, 0xAB, sizeof tail);
        CHECK(memcmp((unsigned char *)&st + offsetof(physiinter_agent_status, steps), tail, sizeof tail) == 0);
    }
    CHECK(unchanged(t, before, n, &b, &b0));
    /* after all that, the tracker still steps */
    CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
    free(bad_state);
    free(before);
    physiinter_tracker_free(t);
    physiinter_tracker_free(NULL);
#undef STEP_FAILS
}

static void test_standing(const physiinter_body_model *model, float h) {
    physiinter_tracker *t = NULL;
    physiinter_agent_status st;
    bufs b;
    float head0[AG];
    int a, i;
    CHECK_STATUS(physiinter_tracker_new(model, NULL, AG, &t), PHYSIINTER_OK);
    rest_targets(&b, h);
    CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
    for (a = 0; a < AG; a++) head0[a] = b.pos[a * POS + 3 * HEAD + 1];
    for (i = 1; i < 120; i++) CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
    for (a = 0; a < AG; a++) {
        float head = b.pos[a * POS + 3 * HEAD + 1], pelvis_x = b.pos[a * POS];
        printf("   standing agent %d: head %.3f m (start %.3f), pelvis x %.3f\n", a, (double)head,
               (double)head0[a], (double)pelvis_x);
        CHECK(head0[a] > h + 0.3f);
        CHECK(fabsf(head - head0[a]) < 0.05f);
        CHECK(fabsf(pelvis_x - 2.0f * (float)a) < 0.05f);
        memset(&st, 0, sizeof st);
        st.struct_size = (uint32_t)sizeof st;
        CHECK_STATUS(physiinter_tracker_status(t, (uint32_t)a, &st), PHYSIINTER_OK);
        CHECK(st.struct_size == sizeof st);
        CHECK(st.failures == 0 && st.failed == 0 && st.recovering == 0);
        CHECK(st.mean_error_m < 0.05f);
        CHECK(st.steps >= 120);
        CHECK(st.mean_assist_up_fraction >= 0.0 && st.mean_assist_up_fraction < 1.0);
    }
    for (i = 0; i < AG * 3; i++) CHECK(isfinite(b.vel[i]) && fabsf(b.vel[i]) < 0.5f);
    physiinter_tracker_free(t);
}

static void test_determinism_and_rollback(const physiinter_body_model *model, float h) {
    physiinter_tracker *t1 = NULL, *t2 = NULL;
    physiinter_tracker_config c;
    bufs b1, b2;
    float *snap, first[POS * AG];
    size_t n = 0, k;
    float maxd = 0.0f;
    int i, identical = 1;
    physiinter_tracker_config_default(&c);
    CHECK_STATUS(physiinter_tracker_new(model, NULL, AG, &t1), PHYSIINTER_OK);
    CHECK_STATUS(physiinter_tracker_new(model, &c, AG, &t2), PHYSIINTER_OK);
    for (i = 0; i < 90; i++) {
        bent_targets(&b1, h, (float)i * DT);
        bent_targets(&b2, h, (float)i * DT);
        if (i % 2) { /* alternate rotation- and position-based targets */
            memcpy(b1.joints, b1.pos, sizeof b1.joints);
            memcpy(b2.joints, b2.pos, sizeof b2.joints);
            CHECK_STATUS(physiinter_tracker_step_positions(t1, b1.joints, POS * AG, DT, b1.pos, POS * AG,
                                                           b1.out_local, ROT * AG, b1.vel, 3 * AG),
                         PHYSIINTER_OK);
            CHECK_STATUS(physiinter_tracker_step_positions(t2, b2.joints, POS * AG, DT, b2.pos, POS * AG,
                                                           b2.out_local, ROT * AG, b2.vel, 3 * AG),
                         PHYSIINTER_OK);
        } else {
            CHECK_STATUS(step_rot(t1, &b1, DT), PHYSIINTER_OK);
            CHECK_STATUS(step_rot(t2, &b2, DT), PHYSIINTER_OK);
        }
        identical = identical && memcmp(b1.pos, b2.pos, sizeof b1.pos) == 0 &&
                    memcmp(b1.out_local, b2.out_local, sizeof b1.out_local) == 0 &&
                    memcmp(b1.vel, b2.vel, sizeof b1.vel) == 0;
    }
    CHECK(identical); /* NULL config and the default struct: the same simulation, bit for bit */
    {
        /* An old-layout struct: the library's defaults for the newer fields, bit for bit. */
        physiinter_tracker_config old;
        physiinter_tracker *t3 = NULL, *t4 = NULL;
        bufs b3, b4;
        int same = 1;
        old_layout_config(&c, &old);
        CHECK_STATUS(physiinter_tracker_new(model, &old, AG, &t3), PHYSIINTER_OK);
        CHECK_STATUS(physiinter_tracker_new(model, &c, AG, &t4), PHYSIINTER_OK);
        for (i = 0; i < 30; i++) {
            bent_targets(&b4, h, (float)i * DT);
            bent_targets(&b3, h, (float)i * DT);
            CHECK_STATUS(step_rot(t4, &b4, DT), PHYSIINTER_OK);
            CHECK_STATUS(step_rot(t3, &b3, DT), PHYSIINTER_OK);
            same = same && memcmp(b4.pos, b3.pos, sizeof b4.pos) == 0 &&
                   memcmp(b4.out_local, b3.out_local, sizeof b4.out_local) == 0;
        }
        CHECK(same);
        physiinter_tracker_free(t3);
        physiinter_tracker_free(t4);
    }
    /* the motion really moved the joints (so equality above is not trivial) */
    CHECK(fabsf(b1.out_local[4 * 4] ) > 0.01f || fabsf(b1.out_local[4 * 5]) > 0.01f);

    /* rollback: snapshot, one tick, restore, the same tick again */
    snap = state_of(t1, &n);
    bent_targets(&b1, h, 2.0f);
    CHECK_STATUS(step_rot(t1, &b1, DT), PHYSIINTER_OK);
    memcpy(first, b1.pos, sizeof first);
    CHECK_STATUS(physiinter_tracker_set_state(t1, snap, n), PHYSIINTER_OK);
    {
        size_t m = 0;
        float *again = state_of(t1, &m), d = 0.0f;
        for (k = 0; k < n && m == n; k++) d = fmaxf(d, fabsf(again[k] - snap[k]));
        CHECK(m == n && d < 1e-5f);
        free(again);
    }
    CHECK_STATUS(step_rot(t1, &b1, DT), PHYSIINTER_OK);
    for (k = 0; k < POS * AG; k++) maxd = fmaxf(maxd, fabsf(first[k] - b1.pos[k]));
    printf("   rollback: replayed tick differs by %.2e m (warm-start caches are not state)\n", (double)maxd);
    /* Close, not bitwise: the solver's warm-start caches are not part of the snapshot (about
     * 1e-8 m for this tick; controller state left out of the snapshot shows as centimetres). */
    CHECK(maxd < 0.001f);
    free(snap);
    physiinter_tracker_free(t1);
    physiinter_tracker_free(t2);
}

static void test_teleport(const physiinter_body_model *model, float h) {
    physiinter_tracker *t = NULL;
    physiinter_agent_status st;
    bufs b;
    int i;
    CHECK_STATUS(physiinter_tracker_new(model, NULL, AG, &t), PHYSIINTER_OK);
    rest_targets(&b, h);
    for (i = 0; i < 30; i++) CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
    b.root[0] += 10.0f; /* agent 0's target jumps 10 m */
    for (i = 0; i < 60; i++) CHECK_STATUS(step_rot(t, &b, DT), PHYSIINTER_OK);
    memset(&st, 0, sizeof st);
    st.struct_size = (uint32_t)sizeof st;
    CHECK_STATUS(physiinter_tracker_status(t, 0, &st), PHYSIINTER_OK);
    printf("   teleport: %u failure(s), error after recovery %.3f m, pelvis x %.2f\n", st.failures,
           (double)st.mean_error_m, (double)b.pos[0]);
    CHECK(st.failures >= 1 && st.mean_error_m < 0.1f);
    CHECK(fabsf(b.pos[0] - 10.0f) < 0.1f && b.pos[1] > 0.5f);
    for (i = 0; i < 3 * AG; i++) CHECK(isfinite(b.vel[i]) && fabsf(b.vel[i]) < 5.0f);
    CHECK_STATUS(physiinter_tracker_status(t, 1, &st), PHYSIINTER_OK);
    CHECK(st.failures == 0);
    physiinter_tracker_free(t);
}

static void test_map_clip(const physiinter_body_model *model, const char *dir) {
    char pa[1024], pb[1024], *json;
    const char *paths[2] = {pa, pb};
    const physiinter_clip *clip = NULL, *out = NULL, *out2 = (const physiinter_clip *)dir;
    const physiinter_report *rep = NULL;
    physiinter_tracker_config c;
    uint32_t p0 = 0, f0 = 0, p1 = 0, f1 = 0;
    float fps0 = 0, fps1 = 0, err = -1.0f;
    size_t n = 0;
    snprintf(pa, sizeof pa, "%s/20_11.bvh", dir);
    snprintf(pb, sizeof pb, "%s/21_11.bvh", dir);
    CHECK_STATUS(physiinter_clip_load_bvh(paths, 2, NULL, &clip), PHYSIINTER_OK);
    if (!clip) return;
    /* bad input first */
    CHECK_ERR(physiinter_map_clip(model, NULL, NULL, &out2, NULL), PHYSIINTER_NULL_ARGUMENT, "clip");
    CHECK_ERR(physiinter_map_clip(NULL, NULL, clip, &out2, NULL), PHYSIINTER_NULL_ARGUMENT, "model");
    CHECK_ERR(physiinter_map_clip(model, NULL, clip, NULL, NULL), PHYSIINTER_NULL_ARGUMENT, "out_clip");
    CHECK_ERR(physiinter_map_clip((const physiinter_body_model *)clip, NULL, clip, &out2, NULL),
              PHYSIINTER_INVALID_HANDLE, "physiinter_body_model");
    physiinter_tracker_config_default(&c);
    c.fail_mean_error = -1.0f;
    CHECK_ERR(physiinter_map_clip(model, &c, clip, &out2, NULL), PHYSIINTER_INVALID_ARGUMENT, "fail_mean_error");
    physiinter_tracker_config_default(&c);
    c.foot_lock_speed = NAN;
    CHECK_ERR(physiinter_map_clip(model, &c, clip, &out2, NULL), PHYSIINTER_NON_FINITE, "foot_lock_speed");
    c.foot_lock_speed = 0.5f;
    c.reserved2[0] = 3;
    CHECK_ERR(physiinter_map_clip(model, &c, clip, &out2, NULL), PHYSIINTER_INVALID_ARGUMENT, "reserved2");
    CHECK(out2 == (const physiinter_clip *)dir);
    /* the real thing */
    CHECK_STATUS(physiinter_map_clip(model, NULL, clip, &out, &rep), PHYSIINTER_OK);
    if (!out || !rep) {
        physiinter_clip_free(clip);
        return;
    }
    physiinter_clip_persons(clip, &p0);
    physiinter_clip_frames(clip, &f0);
    physiinter_clip_fps(clip, &fps0);
    physiinter_clip_persons(out, &p1);
    physiinter_clip_frames(out, &f1);
    physiinter_clip_fps(out, &fps1);
    CHECK(p0 == 2 && p1 == 2 && f0 == f1 && f0 > 30 && fps0 == fps1);
    CHECK_STATUS(physiinter_clip_tracking_error(clip, out, &err), PHYSIINTER_OK);
    CHECK(err > 0.0f && err < 150.0f);
    CHECK_STATUS(physiinter_report_json(rep, NULL, 0, &n), PHYSIINTER_OK);
    json = (char *)malloc(n + 1);
    CHECK_STATUS(physiinter_report_json(rep, json, n + 1, &n), PHYSIINTER_OK);
    CHECK(strstr(json, "\"after\":{") != NULL && strstr(json, "\"before\":{") != NULL);
    CHECK(strstr(json, "\"tracking_error_mm\"") != NULL && strstr(json, "\"success_rate\"") != NULL);
    CHECK(strstr(json, "\"penetration_mm\"") != NULL);
    printf("   map_clip 20_11+21_11: %u x %u frames, tracking error %.1f mm, report %zu bytes\n", p1, f1,
           (double)err, n);
    free(json);
    physiinter_report_free(rep);
    /* without a report, and with the per-clip-only fields changed (no foot locking, no
     * smoothing): they reach the mapping, so the result differs from the default one */
    physiinter_tracker_config_default(&c);
    c.foot_lock_speed = 0.0f;
    c.clip_smoothing_frames = 0.0f;
    out2 = NULL;
    CHECK_STATUS(physiinter_map_clip(model, &c, clip, &out2, NULL), PHYSIINTER_OK);
    if (out2) {
        float d = 0.0f;
        CHECK_STATUS(physiinter_clip_tracking_error(out, out2, &d), PHYSIINTER_OK);
        printf("   map_clip without foot locking and smoothing: %.2f mm from the default result\n", (double)d);
        CHECK(d > 0.0f);
        physiinter_clip_free(out2);
    }
    physiinter_clip_free(out);
    physiinter_clip_free(clip);
}

int main(int argc, char **argv) {
    const char *dir = argc > 1 ? argv[1] : "../shared/data/cmu";
    const physiinter_body_model *model = NULL;
    physiinter_tracker *probe = NULL;
    float h;
    test_config();
    CHECK_STATUS(physiinter_body_model_new(NULL, &model), PHYSIINTER_OK);
    if (!model) return 1;
    CHECK_STATUS(physiinter_tracker_new(model, NULL, 1, &probe), PHYSIINTER_OK);
    h = standing_height(probe);
    physiinter_tracker_free(probe);
    printf("   rest pelvis height on the ground: %.3f m\n", (double)h);
    CHECK(h > 0.8f && h < 1.0f);
    test_newer_fields(model, h);
    test_bad_input(model, h);
    test_standing(model, h);
    test_determinism_and_rollback(model, h);
    test_teleport(model, h);
    test_map_clip(model, dir);
    physiinter_body_model_free(model);
    printf("test_tracker: %d checks, %d failures\n", checks, failures);
    return failures ? 1 : 0;
}

// Test of the tracker part of bindings/cpp/physiinter.hpp: move-only BodyModel and Tracker,
// exceptions carrying status and message (and the tracker unchanged after them), a standing
// run, state get/set, and map_clip on a CMU pair (also with a newer config field set). Run by
// tests/hosts/run.sh (plain, CMake, and under ASan+UBSan). argv[1]: the CMU data folder.
#include "physiinter.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

static int failures = 0;
#define CHECK(c)                                                                           \
    do {                                                                                   \
        if (!(c)) {                                                                        \
            failures++;                                                                    \
            std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c);      \
        }                                                                                  \
    } while (0)

static_assert(!std::is_copy_constructible<physiinter::Tracker>::value, "Tracker must be move-only");
static_assert(!std::is_copy_assignable<physiinter::BodyModel>::value, "BodyModel must be move-only");
static_assert(std::is_nothrow_move_constructible<physiinter::Tracker>::value, "Tracker movable");

constexpr int NJ = PHYSIINTER_NUM_JOINTS;

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: test_tracker CMU_DIR\n");
        return 2;
    }
    const std::string cmu = argv[1];
    physiinter::check_abi();

    physiinter_tracker_config cfg = physiinter::tracker_config_default();
    CHECK(cfg.struct_size == sizeof cfg && cfg.physics_hz > 0.0f);
    physiinter::BodyModel model = physiinter::BodyModel::create(&cfg);
    physiinter::Tracker tracker = physiinter::Tracker::create(model, 2);
    physiinter::Tracker moved = std::move(tracker);
    CHECK(!tracker && moved && moved.agents() == 2);

    // rest-pose targets, pelvis at the standing height, 2 m apart
    std::vector<float> root(6), local(size_t(2) * NJ * 4, 0.0f);
    for (int a = 0; a < 2; a++) {
        root[size_t(3 * a)] = 2.0f * float(a);
        root[size_t(3 * a + 1)] = 0.89f;
        for (int j = 0; j < NJ; j++) local[size_t((a * NJ + j) * 4 + 3)] = 1.0f;
    }
    physiinter::Poses out = moved.make_poses();
    for (int i = 0; i < 90; i++) moved.step(root, local, 1.0f / 60.0f, out);
    for (uint32_t a = 0; a < 2; a++) {
        const physiinter_agent_status s = moved.status(a);
        CHECK(s.failures == 0 && s.mean_error_m < 0.05f);
        CHECK(out.joint(a, 15)[1] > 1.4f);  // head up
        CHECK(std::fabs(out.joint(a, 0)[0] - 2.0f * float(a)) < 0.05f);
    }

    // bad input: Error with status and message; the tracker unchanged
    const std::vector<float> before = moved.get_state();
    bool threw = false;
    try {
        moved.step(root, local, -1.0f, out);
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_INVALID_ARGUMENT &&
                std::string(e.what()).find("dt") != std::string::npos;
    }
    CHECK(threw);
    threw = false;
    std::vector<float> bad = local;
    bad[size_t(NJ * 4 + 8)] = NAN;
    try {
        moved.step(root, bad, 1.0f / 60.0f, out);
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_NON_FINITE &&
                std::string(e.what()).find("agent 1") != std::string::npos;
    }
    CHECK(threw);
    threw = false;
    try {
        moved.status(5);
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_INVALID_ARGUMENT;
    }
    CHECK(threw);
    threw = false;
    try {
        moved.set_state(std::vector<float>(3, 0.0f));
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_INVALID_ARGUMENT;
    }
    CHECK(threw);
    CHECK(moved.get_state() == before);

    // state: snapshot, a few ticks, restore
    std::vector<float> snap;
    moved.get_state(snap);
    CHECK(snap.size() == moved.state_size());
    for (int i = 0; i < 5; i++) moved.step(root, local, 1.0f / 60.0f, out);
    moved.set_state(snap);
    std::vector<float> again = moved.get_state();
    float d = 0.0f;
    for (size_t k = 0; k < snap.size(); k++) d = std::fmax(d, std::fabs(again[k] - snap[k]));
    CHECK(d < 1e-5f);

    // per-clip mapping
    physiinter::Clip clip = physiinter::Clip::load_bvh({cmu + "/20_11.bvh", cmu + "/21_11.bvh"});
    physiinter::Mapped m = physiinter::map_clip(model, clip);
    CHECK(m.clip.persons() == clip.persons() && m.clip.frames() == clip.frames());
    CHECK(m.clip.fps() == clip.fps());
    const std::string json = m.report.json();
    CHECK(json.find("\"after\":{") != std::string::npos);
    CHECK(json.find("\"tracking_error_mm\"") != std::string::npos);
    const float err = clip.tracking_error_mm(m.clip);
    CHECK(err > 0.0f && err < 150.0f);

    // the newer config fields: per-clip foot locking off changes the result; a bad value
    // throws with the field's name
    physiinter_tracker_config no_lock = physiinter::tracker_config_default();
    no_lock.foot_lock_speed = 0.0f;
    physiinter::Mapped m2 = physiinter::map_clip(model, clip, &no_lock);
    CHECK(m.clip.tracking_error_mm(m2.clip) > 0.0f);
    physiinter_tracker_config bad_cfg = physiinter::tracker_config_default();
    bad_cfg.output_from_positions = 2;
    threw = false;
    try {
        physiinter::Tracker::create(model, 1, &bad_cfg);
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_INVALID_ARGUMENT &&
                std::string(e.what()).find("output_from_positions") != std::string::npos;
    }
    CHECK(threw);

    if (failures) {
        std::fprintf(stderr, "test_tracker: %d failure(s)\n", failures);
        return 1;
    }
    std::printf("test_tracker: all checks passed (map_clip tracking error %.1f mm)\n", double(err));
    return 0;
}

// Test of bindings/cpp/physiinter.hpp: RAII and move-only handles, exceptions carrying the
// status and message, copy-out into vectors, generation with a progress callback (cancel
// and exceptions thrown from it), and jobs. Run by tests/hosts/run.sh (plain and under
// ASan+UBSan). argv[1]: CMU data folder, argv[2]: model bundle.
#include "physiinter.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <type_traits>

static int failures = 0;
#define CHECK(c)                                                                 \
    do {                                                                         \
        if (!(c)) {                                                              \
            failures++;                                                          \
            std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c); \
        }                                                                        \
    } while (0)

static_assert(!std::is_copy_constructible<physiinter::Clip>::value, "Clip must be move-only");
static_assert(!std::is_copy_assignable<physiinter::Generator>::value, "Generator move-only");
static_assert(std::is_nothrow_move_constructible<physiinter::Job>::value, "Job movable");

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: test_wrapper CMU_DIR MODEL_DIR\n");
        return 2;
    }
    const std::string cmu = argv[1], model = argv[2];
    physiinter::check_abi();
    CHECK(physiinter::version() == PHYSIINTER_VERSION_STRING);

    // clips: load, shape, copy-out, move semantics
    physiinter::Clip clip = physiinter::Clip::load_bvh({cmu + "/20_02.bvh", cmu + "/21_02.bvh"});
    const uint32_t persons = clip.persons(), frames = clip.frames();
    CHECK(persons == 2 && frames > 10 && std::fabs(clip.fps() - 30.0f) < 1e-3f);
    std::vector<float> pos = clip.positions(), rot = clip.rotations();
    CHECK(pos.size() == size_t(persons) * frames * PHYSIINTER_NUM_JOINTS * 3);
    CHECK(rot.size() == size_t(persons) * frames * PHYSIINTER_NUM_JOINTS * 4);
    const physiinter_metrics m = clip.metrics();
    CHECK(m.persons == 2 && m.frames == frames && m.has_interpenetration == 1);
    CHECK(std::isfinite(m.penetration_mm) && m.mpjpe_pos_rot_mm < 1.0f);
    CHECK(clip.tracking_error_mm(clip) == 0.0f);
    physiinter::Clip moved = std::move(clip);
    CHECK(!clip && moved && moved.frames() == frames);
    moved = physiinter::Clip::load_bvh({cmu + "/131_01.bvh"});  // move-assign frees the old one
    CHECK(moved.persons() == 1);

    // exceptions carry the status and the library's message
    bool threw = false;
    try {
        physiinter::Clip::load_bvh({cmu + "/does_not_exist.bvh"});
    } catch (const physiinter::Error &e) {
        threw = true;
        CHECK(e.status() == PHYSIINTER_IO_ERROR);
        CHECK(std::string(e.what()).find("does_not_exist.bvh") != std::string::npos);
    }
    CHECK(threw);

    // generation
    physiinter::Generator gen = physiinter::Generator::open(model, "", 2);
    physiinter::Request req("two people shake hands");
    req.seconds(1.0f).seed(3).physics(false);
    int calls = 0;
    physiinter::Generated g = gen.generate(req, [&](const physiinter_progress &p) {
        calls++;
        return p.fraction <= 1.0f;
    });
    CHECK(calls > 3 && g.clip.persons() == 2 && g.clip.frames() == 30);
    CHECK(g.report.json().find("\"frames\":30") != std::string::npos);
    std::vector<float> gp = g.clip.positions();
    bool finite = true;
    for (float v : gp) finite = finite && std::isfinite(v);
    CHECK(finite);

    // cancel from the callback
    threw = false;
    try {
        gen.generate(req, [](const physiinter_progress &p) { return p.step < 2; });
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_CANCELLED;
    }
    CHECK(threw);
    // an exception thrown by the callback cancels and comes back here, not through Rust
    threw = false;
    try {
        gen.generate(req, [](const physiinter_progress &p) -> bool {
            if (p.step >= 1) throw std::logic_error("from the callback");
            return true;
        });
    } catch (const std::logic_error &e) {
        threw = std::string(e.what()) == "from the callback";
    }
    CHECK(threw);

    // jobs
    physiinter::Job job = gen.submit(req);
    physiinter::Generated jg = job.wait();
    CHECK(jg.clip.frames() == 30);
    physiinter::Request long_req("two people dance");
    long_req.seconds(8.0f).physics(false);
    physiinter::Job j2 = gen.submit(long_req);
    j2.cancel();
    threw = false;
    try {
        j2.wait();
    } catch (const physiinter::Error &e) {
        threw = e.status() == PHYSIINTER_CANCELLED;
    }
    CHECK(threw);
    {
        physiinter::Job j3 = gen.submit(long_req);  // destroyed while running: cancels, waits
    }

    if (failures) {
        std::fprintf(stderr, "test_wrapper: %d failure(s)\n", failures);
        return 1;
    }
    std::printf("test_wrapper: all checks passed\n");
    return 0;
}

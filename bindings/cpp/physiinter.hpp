// physiinter.hpp -- header-only C++17 RAII wrapper of the PhysiInter C ABI (physiinter.h).
//
// Handles are move-only classes that free their C handle in the destructor; failures throw
// physiinter::Error carrying the status code and the library's message. Per-frame data goes
// into caller-owned buffers (std::vector or spans you provide); nothing here allocates per
// tick except where a std::vector is returned by value for convenience.
#ifndef PHYSIINTER_HPP
#define PHYSIINTER_HPP

#include "physiinter.h"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace physiinter {

/// A failed call: `status()` is the PHYSIINTER_* code, `what()` the library's message.
class Error : public std::runtime_error {
public:
    Error(physiinter_status status, const std::string &message)
        : std::runtime_error(message), status_(status) {}
    /// The status code of the failed call.
    physiinter_status status() const noexcept { return status_; }

private:
    physiinter_status status_;
};

namespace detail {
/// Copy a string out through a (buf, len, out_written) function.
template <class F>
inline std::string copy_string(F &&f) {
    size_t n = 0;
    if (f(nullptr, 0, &n) != PHYSIINTER_OK) return std::string();
    std::string s(n + 1, '\0');
    if (f(&s[0], s.size(), &n) != PHYSIINTER_OK) return std::string();
    s.resize(n);
    return s;
}

/// Throw Error for a non-zero status, with this thread's last error text.
inline void check(physiinter_status st, const char *what) {
    if (st == PHYSIINTER_OK) return;
    std::string msg = copy_string([](char *b, size_t l, size_t *w) {
        return physiinter_last_error_message(b, l, w);
    });
    if (msg.empty()) {
        msg = copy_string([st](char *b, size_t l, size_t *w) {
            return physiinter_status_message(static_cast<uint32_t>(st), b, l, w);
        });
    }
    if (msg.rfind(what, 0) == 0) throw Error(st, msg);
    throw Error(st, std::string(what) + ": " + msg);
}

/// A move-only owner of a C handle `T` released by `Free`.
template <class T, void (*Free)(T *)>
class Handle {
public:
    Handle() noexcept = default;
    explicit Handle(T *p) noexcept : p_(p) {}
    Handle(const Handle &) = delete;
    Handle &operator=(const Handle &) = delete;
    Handle(Handle &&o) noexcept : p_(std::exchange(o.p_, nullptr)) {}
    Handle &operator=(Handle &&o) noexcept {
        if (this != &o) {
            reset();
            p_ = std::exchange(o.p_, nullptr);
        }
        return *this;
    }
    ~Handle() { reset(); }
    /// Free the handle now (idempotent).
    void reset() noexcept {
        if (p_) Free(p_);
        p_ = nullptr;
    }
    /// The raw C handle (still owned by this object).
    T *get() const noexcept { return p_; }
    /// Give up ownership and return the raw handle.
    T *release() noexcept { return std::exchange(p_, nullptr); }
    explicit operator bool() const noexcept { return p_ != nullptr; }

protected:
    T *p_ = nullptr;
};

}  // namespace detail

/// Library version string and ABI check.
inline std::string version() { return physiinter_version(); }
/// Throws unless the loaded library's ABI matches this header's.
inline void check_abi() {
    if (physiinter_abi_version() != PHYSIINTER_ABI_VERSION)
        throw Error(PHYSIINTER_INVALID_ARGUMENT, "physiinter: library ABI version " +
                                                     std::to_string(physiinter_abi_version()) +
                                                     " != header " +
                                                     std::to_string(PHYSIINTER_ABI_VERSION));
}

/// A motion clip (shared, read-only, thread-safe).
class Clip : public detail::Handle<const physiinter_clip, physiinter_clip_free> {
public:
    using Handle::Handle;

    /// Load one BVH per person (one world frame), retargeted to the standard skeleton.
    static Clip load_bvh(const std::vector<std::string> &paths, float target_fps = 30.0f,
                         bool calibrate_floor = true) {
        std::vector<const char *> c;
        c.reserve(paths.size());
        for (const auto &p : paths) c.push_back(p.c_str());
        physiinter_bvh_options o;
        detail::check(physiinter_bvh_options_default(&o), "physiinter_bvh_options_default");
        o.target_fps = target_fps;
        o.calibrate_floor = calibrate_floor ? 1 : 0;
        const physiinter_clip *out = nullptr;
        detail::check(physiinter_clip_load_bvh(c.data(), c.size(), &o, &out),
                      "physiinter_clip_load_bvh");
        return Clip(out);
    }

    /// Number of persons.
    uint32_t persons() const {
        uint32_t v = 0;
        detail::check(physiinter_clip_persons(get(), &v), "physiinter_clip_persons");
        return v;
    }
    /// Frames per person.
    uint32_t frames() const {
        uint32_t v = 0;
        detail::check(physiinter_clip_frames(get(), &v), "physiinter_clip_frames");
        return v;
    }
    /// Frame rate.
    float fps() const {
        float v = 0;
        detail::check(physiinter_clip_fps(get(), &v), "physiinter_clip_fps");
        return v;
    }
    /// Positions [person][frame][joint][xyz] (persons*frames*24*3 floats).
    std::vector<float> positions() const {
        return floats(physiinter_clip_positions, "physiinter_clip_positions");
    }
    /// Local rotations as quaternions [person][frame][joint][xyzw].
    std::vector<float> rotations() const {
        return floats(physiinter_clip_rotations, "physiinter_clip_rotations");
    }
    /// Physical metrics (DESIGN §5). Throws if the library filled a different size than this
    /// header's struct (a header/library mismatch).
    physiinter_metrics metrics() const {
        physiinter_metrics m{};
        m.struct_size = static_cast<uint32_t>(sizeof m);
        detail::check(physiinter_clip_metrics(get(), &m), "physiinter_clip_metrics");
        if (m.struct_size != sizeof m)
            throw Error(PHYSIINTER_INVALID_STRUCT_SIZE,
                        "physiinter_metrics: library filled " + std::to_string(m.struct_size) +
                            " bytes, header has " + std::to_string(sizeof m));
        return m;
    }
    /// Mean body-joint distance to `other` (same persons and frames), millimetres.
    float tracking_error_mm(const Clip &other) const {
        float v = 0;
        detail::check(physiinter_clip_tracking_error(get(), other.get(), &v),
                      "physiinter_clip_tracking_error");
        return v;
    }
    /// Write `{prefix}_0.bvh`, ...; returns the number of files.
    size_t save_bvh(const std::string &prefix) const {
        size_t n = 0;
        detail::check(physiinter_clip_save_bvh(get(), prefix.c_str(), &n),
                      "physiinter_clip_save_bvh");
        return n;
    }

private:
    template <class F>
    std::vector<float> floats(F f, const char *what) const {
        size_t n = 0;
        detail::check(f(get(), nullptr, 0, &n), what);
        std::vector<float> v(n);
        detail::check(f(get(), v.data(), v.size(), &n), what);
        return v;
    }
};

/// A generation report; `json()` is its JSON text.
class Report : public detail::Handle<const physiinter_report, physiinter_report_free> {
public:
    using Handle::Handle;
    /// The report as one JSON object.
    std::string json() const {
        const physiinter_report *r = get();
        return detail::copy_string(
            [r](char *b, size_t l, size_t *w) { return physiinter_report_json(r, b, l, w); });
    }
};

/// A generation request with the library's defaults; set fields through `raw()` or helpers.
class Request {
public:
    explicit Request(std::string text) : text_(std::move(text)) {
        detail::check(physiinter_request_default(&r_), "physiinter_request_default");
    }
    Request &seconds(float s) { r_.seconds = s; return *this; }
    Request &frames(uint32_t f) { r_.frames = f; return *this; }
    Request &seed(uint64_t s) { r_.seed = s; return *this; }
    Request &steps(uint32_t s) { r_.steps = s; return *this; }
    Request &physics(bool on) { r_.physics = on ? 1 : 0; return *this; }
    /// The C struct (its `text` points into this object).
    const physiinter_request *c() {
        r_.text = text_.c_str();
        return &r_;
    }
    /// The C struct, for fields without a helper.
    physiinter_request &raw() { return r_; }

private:
    std::string text_;
    physiinter_request r_{};
};

/// Result of a generation.
struct Generated {
    Clip clip;
    Report report;
};

/// A running generation (thread-safe; the destructor cancels and waits).
class Job : public detail::Handle<const physiinter_job, physiinter_job_free> {
public:
    using Handle::Handle;
    /// Progress now; `finished` set when done.
    physiinter_progress poll(bool *finished = nullptr) const {
        physiinter_progress p{};
        uint8_t fin = 0;
        detail::check(physiinter_job_poll(get(), &p, &fin), "physiinter_job_poll");
        if (finished) *finished = fin != 0;
        return p;
    }
    /// Ask the job to stop.
    void cancel() const { detail::check(physiinter_job_cancel(get()), "physiinter_job_cancel"); }
    /// Block until finished and take the result (throws the job's error).
    Generated wait() const {
        const physiinter_clip *c = nullptr;
        const physiinter_report *r = nullptr;
        detail::check(physiinter_job_wait(get(), &c, &r), "physiinter_job_wait");
        return Generated{Clip(c), Report(r)};
    }
};

/// A loaded model bundle (shared, thread-safe).
class Generator : public detail::Handle<const physiinter_generator, physiinter_generator_free> {
public:
    using Handle::Handle;
    /// Progress callback: return false to cancel.
    using ProgressFn = std::function<bool(const physiinter_progress &)>;

    /// Load a bundle; empty strings mean the library's defaults.
    static Generator open(const std::string &model_dir = std::string(),
                          const std::string &ort_library = std::string(), uint32_t threads = 0) {
        physiinter_generator_config cfg;
        detail::check(physiinter_generator_config_default(&cfg),
                      "physiinter_generator_config_default");
        cfg.threads = threads;
        if (!model_dir.empty()) cfg.model_dir = model_dir.c_str();
        if (!ort_library.empty()) cfg.ort_library = ort_library.c_str();
        const physiinter_generator *g = nullptr;
        detail::check(physiinter_generator_new(&cfg, &g), "physiinter_generator_new");
        return Generator(g);
    }

    /// Generate (blocking). An exception thrown by `progress` cancels and is rethrown here.
    Generated generate(Request &req, const ProgressFn &progress = ProgressFn()) const {
        struct Ctx {
            const ProgressFn *fn;
            std::exception_ptr error;
        } ctx{&progress, nullptr};
        auto tramp = [](const physiinter_progress *p, void *ud) -> uint8_t {
            Ctx *c = static_cast<Ctx *>(ud);
            try {
                return (*c->fn)(*p) ? 1 : 0;
            } catch (...) {  // never unwind into the library
                c->error = std::current_exception();
                return 0;
            }
        };
        const physiinter_clip *c = nullptr;
        const physiinter_report *r = nullptr;
        physiinter_status st = physiinter_generate(get(), req.c(), progress ? +tramp : nullptr,
                                                   &ctx, &c, &r);
        Generated out{Clip(c), Report(r)};
        if (ctx.error) std::rethrow_exception(ctx.error);
        detail::check(st, "physiinter_generate");
        return out;
    }

    /// Start a generation on a library worker thread.
    Job submit(Request &req) const {
        const physiinter_job *j = nullptr;
        detail::check(physiinter_generate_submit(get(), req.c(), &j),
                      "physiinter_generate_submit");
        return Job(j);
    }
};

// ------------------------------------------------------------------ physical mapping (tracker)

/// The library's default tracker configuration (edit fields, pass it on).
inline physiinter_tracker_config tracker_config_default() {
    physiinter_tracker_config c{};
    detail::check(physiinter_tracker_config_default(&c), "physiinter_tracker_config_default");
    return c;
}

/// The humanoid body model of the tracker (shared, read-only, thread-safe).
class BodyModel : public detail::Handle<const physiinter_body_model, physiinter_body_model_free> {
public:
    using Handle::Handle;
    /// The standard body for `config` (nullptr = the library's defaults).
    static BodyModel create(const physiinter_tracker_config *config = nullptr) {
        const physiinter_body_model *m = nullptr;
        detail::check(physiinter_body_model_new(config, &m), "physiinter_body_model_new");
        return BodyModel(m);
    }
};

/// Caller-owned output buffers of one tick, sized for a tracker's agents (agent-major):
/// `positions` 72 floats per agent (24 global joint positions, m), `local` 96 per agent (24
/// local quaternions x, y, z, w), `root_velocity` 3 per agent (m/s). Reused every tick.
struct Poses {
    std::vector<float> positions, local, root_velocity;
    /// Buffers for `agents` agents.
    explicit Poses(uint32_t agents = 0)
        : positions(size_t(agents) * PHYSIINTER_NUM_JOINTS * 3),
          local(size_t(agents) * PHYSIINTER_NUM_JOINTS * 4),
          root_velocity(size_t(agents) * 3) {}
    /// Joint `j` of agent `a` (pointer to x, y, z).
    const float *joint(uint32_t a, uint32_t j) const {
        return &positions[(size_t(a) * PHYSIINTER_NUM_JOINTS + j) * 3];
    }
};

/// The per-tick multi-agent tracker (OWNED: one call at a time; calls on one tracker must not
/// overlap -- an overlapping call throws Error with PHYSIINTER_HANDLE_BUSY). Stepping does not
/// allocate. On any error the tracker is left exactly as before the call.
class Tracker : public detail::Handle<physiinter_tracker, physiinter_tracker_free> {
public:
    using Handle::Handle;

    /// `agents` (1..16) humanoids of `model` (which may be destroyed afterwards).
    static Tracker create(const BodyModel &model, uint32_t agents,
                          const physiinter_tracker_config *config = nullptr) {
        physiinter_tracker *t = nullptr;
        detail::check(physiinter_tracker_new(model.get(), config, agents, &t), "physiinter_tracker_new");
        return Tracker(t);
    }
    /// Number of agents.
    uint32_t agents() const {
        uint32_t n = 0;
        detail::check(physiinter_tracker_agents(get(), &n), "physiinter_tracker_agents");
        return n;
    }
    /// Output buffers sized for this tracker.
    Poses make_poses() const { return Poses(agents()); }

    /// Place `agent`: `root` 3 floats (m), `local` 96 floats (24 quaternions x, y, z, w),
    /// `root_velocity` 3 floats (m/s) or nullptr for rest.
    void reset(uint32_t agent, const float *root, const float *local,
               const float *root_velocity = nullptr) {
        detail::check(physiinter_tracker_reset(get(), agent, root, 3, local, PHYSIINTER_NUM_JOINTS * 4,
                                               root_velocity, root_velocity ? 3 : 0),
                      "physiinter_tracker_reset");
    }
    /// One tick toward rotation targets (`root` 3 per agent, `local` 96 per agent).
    void step(const float *root, size_t root_len, const float *local, size_t local_len, float dt,
              Poses &out) {
        detail::check(physiinter_tracker_step_rotations(
                          get(), root, root_len, local, local_len, dt, out.positions.data(),
                          out.positions.size(), out.local.data(), out.local.size(),
                          out.root_velocity.data(), out.root_velocity.size()),
                      "physiinter_tracker_step_rotations");
    }
    /// One tick toward rotation targets held in vectors.
    void step(const std::vector<float> &root, const std::vector<float> &local, float dt, Poses &out) {
        step(root.data(), root.size(), local.data(), local.size(), dt, out);
    }
    /// One tick toward position targets (`joints` 72 floats per agent; IK inside).
    void step_positions(const std::vector<float> &joints, float dt, Poses &out) {
        detail::check(physiinter_tracker_step_positions(
                          get(), joints.data(), joints.size(), dt, out.positions.data(),
                          out.positions.size(), out.local.data(), out.local.size(),
                          out.root_velocity.data(), out.root_velocity.size()),
                      "physiinter_tracker_step_positions");
    }
    /// Floats in a state snapshot.
    size_t state_size() const {
        size_t n = 0;
        detail::check(physiinter_tracker_state_size(get(), &n), "physiinter_tracker_state_size");
        return n;
    }
    /// Snapshot into `out` (resized to `state_size()`; reuse it to avoid allocation).
    void get_state(std::vector<float> &out) const {
        out.resize(state_size());
        size_t n = 0;
        detail::check(physiinter_tracker_get_state(get(), out.data(), out.size(), &n),
                      "physiinter_tracker_get_state");
    }
    /// A new snapshot.
    std::vector<float> get_state() const {
        std::vector<float> s;
        get_state(s);
        return s;
    }
    /// Restore a snapshot of a tracker with the same agent count.
    void set_state(const std::vector<float> &state) {
        detail::check(physiinter_tracker_set_state(get(), state.data(), state.size()),
                      "physiinter_tracker_set_state");
    }
    /// Status of `agent` after the last tick.
    physiinter_agent_status status(uint32_t agent) const {
        physiinter_agent_status s{};
        s.struct_size = static_cast<uint32_t>(sizeof s);
        detail::check(physiinter_tracker_status(get(), agent, &s), "physiinter_tracker_status");
        if (s.struct_size != sizeof s)
            throw Error(PHYSIINTER_INVALID_STRUCT_SIZE,
                        "physiinter_agent_status: library filled " + std::to_string(s.struct_size) +
                            " bytes, header has " + std::to_string(sizeof s));
        return s;
    }
};

/// Result of map_clip: the corrected clip and its report (JSON with `before`, `after`, ...).
struct Mapped {
    Clip clip;
    Report report;
};

/// Physical mapping of a whole clip (runs on this thread).
inline Mapped map_clip(const BodyModel &model, const Clip &clip,
                       const physiinter_tracker_config *config = nullptr) {
    const physiinter_clip *c = nullptr;
    const physiinter_report *r = nullptr;
    detail::check(physiinter_map_clip(model.get(), config, clip.get(), &c, &r), "physiinter_map_clip");
    return Mapped{Clip(c), Report(r)};
}

}  // namespace physiinter

#endif  // PHYSIINTER_HPP

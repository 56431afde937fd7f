// Console commands of the mission and the object library:
//   mission start X Y Z | mission status | mission abort | mission wait [TIMEOUT_S]
//   mission export FILE.ply (the last mission's object model, once it has ended)
//   mission weigh (the last weighing of the held object)
//   mission prior [DENSITY] (the density prior of the model's mass, kg/m3; default 500)
//   library list | library show ID | library forget ID
#include <cstdio>

#include "firmware/firmware.hpp"
#include "firmware/object_library.hpp"
#include "firmware/mission.hpp"
#include "algo/pointcloud/ply_io.hpp"

namespace magpie::fw {

struct MissionCommands {
  static Mission& of(void* ctx) { return *static_cast<Mission*>(ctx); }

  static bool poll_wait(void* ctx, Reply& out, Status& st) {
    Mission& m = of(ctx);
    const std::uint64_t t = m.now();
    if (m.finished()) {
      char d[320];
      m.describe(d, sizeof d);
      if (m.state() == MissionState::done) {
        out.summary("mission %s", d);
        st = Status();
      } else if (m.state() == MissionState::aborted) {
        st = Error::make(Err::busy, "mission aborted: %s", m.last_error().text);
      } else {
        st = Error::make(m.last_error().code, "mission failed: %s", m.last_error().text);
      }
      return true;
    }
    if (m.state() == MissionState::idle) {
      st = Error::make(Err::not_found, "no mission started");
      return true;
    }
    if (t >= m.wait_timeout_us_) {
      st = Error::make(Err::timeout, "mission still in %s at t=%.3f", mission_state_name(m.state()),
                       static_cast<double>(t) * 1e-6);
      return true;
    }
    return false;
  }

  static Status cmd_mission(void* ctx, const Args& a, Reply& out, Pending& later) {
    Mission& m = of(ctx);
    constexpr const char* kUsage =
        "mission start X Y Z | status | abort | wait [TIMEOUT_S] | export FILE.ply | weigh | prior [DENSITY]";
    if (a.n == 4 && a[0] == "start") {
      double v[3];
      static const char* kNames[] = {"X", "Y", "Z"};
      for (int i = 0; i < 3; ++i) {
        auto d = parse_double(a[i + 1], kNames[i]);
        if (!d) return d.error();
        v[i] = *d;
      }
      MAGPIE_TRY(m.start(Vec3(v[0], v[1], v[2])));
      out.summary("mission started object=%.3f,%.3f,%.3f", v[0], v[1], v[2]);
      return {};
    }
    if (a.n == 1 && a[0] == "status") {
      for (int s = static_cast<int>(MissionState::prepare); s <= static_cast<int>(MissionState::store); ++s) {
        const auto st = static_cast<MissionState>(s);
        const double secs = m.state_seconds(st);
        if (secs > 0) out.line("phase %s %.3f", mission_state_name(st), secs);
      }
      char w[320];
      m.describe_weighing(w, sizeof w);
      out.line("%s", w);
      out.line("replan %s", m.weighing().replan);
      char d[320];
      m.describe(d, sizeof d);
      out.summary("mission %s", d);
      return {};
    }
    if ((a.n == 1 || a.n == 2) && a[0] == "prior") {
      if (a.n == 2) {
        if (m.active()) return Error::make(Err::busy, "mission prior: a mission is running (state %s)", mission_state_name(m.state()));
        auto d = parse_double(a[1], "DENSITY");
        if (!d) return d.error();
        if (!(*d >= 50 && *d <= 5000)) return Error::make(Err::out_of_range, "density %.1f outside [50, 5000] kg/m3", *d);
        m.work().set_density_prior(*d);
      }
      out.summary("mission prior density=%.0fkg/m3", m.work().density_prior());
      return {};
    }
    if (a.n == 1 && a[0] == "weigh") {
      out.line("replan %s", m.weighing().replan);
      char w[320];
      m.describe_weighing(w, sizeof w);
      out.summary("%s", w);
      return {};
    }
    if (a.n == 1 && a[0] == "abort") {
      if (!m.active()) return Error::make(Err::not_found, "no mission running (state %s)", mission_state_name(m.state()));
      m.abort("console");
      out.summary("mission aborted");
      return {};
    }
    if ((a.n == 1 || a.n == 2) && a[0] == "wait") {
      double timeout = 1800;
      if (a.n == 2) {
        auto t = parse_double(a[1], "TIMEOUT_S");
        if (!t) return t.error();
        if (!(*t > 0 && *t <= 36000)) return Error::make(Err::out_of_range, "timeout outside (0, 36000] s");
        timeout = *t;
      }
      if (m.state() == MissionState::idle) return Error::make(Err::not_found, "no mission started");
      m.wait_timeout_us_ = m.now() + static_cast<std::uint64_t>(timeout * 1e6);
      later = Pending{&poll_wait, ctx};
      return {};
    }
    if (a.n == 2 && a[0] == "export") {
      char name[128];
      MAGPIE_TRY(copy_token(a[1], name, sizeof name, "file name"));
      MAGPIE_TRY(check_export_name(name));
      // The model is read where the mission left it, so not while a mission may still write it.
      if (m.active()) return Error::make(Err::busy, "mission export: a mission is running (state %s)", mission_state_name(m.state()));
      const auto pts = m.work().model_points();
      if (pts.empty())
        return Error::make(Err::not_found, "mission export: no object model (none was made, or the modeling arena has been reused)");
      // A job-context command: encoding the PLY allocates outside the arenas (as `model export`).
      const std::string ply = pc::encode_ply(pts, pc::PlyFormat::binary_little_endian, true);
      MAGPIE_TRY(m.firmware().board().storage().write_atomic(name, ply.data(), ply.size()));
      out.summary("mission exported %zu model points to %s (%zu bytes)", pts.size(), name, ply.size());
      return {};
    }
    return Error::make(Err::bad_argument, "usage: %s", kUsage);
  }

  static Status cmd_library(void* ctx, const Args& a, Reply& out, Pending&) {
    Mission& m = of(ctx);
    ObjectLibrary& lib = m.library();
    hal::Storage& st = m.firmware().board().storage();
    constexpr const char* kUsage = "library list | show ID | forget ID";
    if (m.active()) {
      if (!(a.n == 1 && a[0] == "list")) return Error::make(Err::busy, "library: a mission is using it");
    } else {
      (void)lib.load(st);  // what storage holds now; the note says what was read
    }
    if (a.n == 1 && a[0] == "list") {
      out.line("library v1 id stored_s points grasps dims_mm position");
      for (int i = 0; i < lib.count(); ++i) {
        const LibraryEntry& e = lib.at(i);
        out.line("entry %s %.3f %d %d %.0fx%.0fx%.0f %.3f,%.3f,%.3f", e.id, static_cast<double>(e.stored_us) * 1e-6,
                 e.points, e.grasps, e.dims.x() * 1000, e.dims.y() * 1000, e.dims.z() * 1000, e.position.x(),
                 e.position.y(), e.position.z());
      }
      out.summary("library %d entries (%s)", lib.count(), lib.note());
      return {};
    }
    if (a.n == 2 && (a[0] == "show" || a[0] == "forget")) {
      const LibraryEntry* e = lib.find(a[1]);
      if (!e) return Error::make(Err::not_found, "library: no entry '%.*s'", static_cast<int>(a[1].size()), a[1].data());
      if (a[0] == "forget") {
        char id[16];
        std::snprintf(id, sizeof id, "%s", e->id);
        MAGPIE_TRY(lib.forget(st, id));
        out.summary("library forgot %s (%d left)", id, lib.count());
        return {};
      }
      out.line("id %s", e->id);
      out.line("stored_s %.3f", static_cast<double>(e->stored_us) * 1e-6);
      out.line("position %.4f %.4f %.4f", e->position.x(), e->position.y(), e->position.z());
      out.line("dims_m %.4f %.4f %.4f", e->dims.x(), e->dims.y(), e->dims.z());
      out.line("points %d", e->points);
      out.line("grasps %d", e->grasps);
      out.line("mass_kg %.3f %s", e->mass, e->mass <= 0 ? "unknown" : e->weighed ? "weighed" : "model");
      out.line("signature_pixels %d", e->look.pixels);
      out.line("files lib-%s.ply lib-%s-grasps.json", e->id, e->id);
      out.summary("library entry %s", e->id);
      return {};
    }
    return Error::make(Err::bad_argument, "usage: %s", kUsage);
  }
};

namespace {
constexpr Command kMissionCommands[] = {
    {"mission", "mission start X Y Z | status | abort | wait [T] | export FILE.ply | weigh | prior [D]",
     "pick-and-carry: model the object at X Y Z, grasp it, hand it to the person", &MissionCommands::cmd_mission},
    {"library", "library list | show ID | forget ID", "object library: stored models and grasps",
     &MissionCommands::cmd_library},
};
}  // namespace

CommandGroup Mission::commands() { return CommandGroup{kMissionCommands, this}; }

}  // namespace magpie::fw

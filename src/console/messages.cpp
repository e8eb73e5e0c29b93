// The console's messages: the "state" JSON of a snapshot (written by hand with std::to_chars: it runs at up to
// 125 Hz on the server thread and is about 8 kB), the page's event messages (nlohmann-json, validated through the
// same event grammar as the gamepad mapping and the timeline), and the --console endpoint.
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "locoman/console/console.hpp"
#include "locoman/core/error.hpp"
#include "locoman/input/event_spec.hpp"

#ifndef LOCOMAN_CONSOLE_WEB_ROOT
#define LOCOMAN_CONSOLE_WEB_ROOT "web/console"
#endif

namespace locoman::console {

namespace {

struct Writer {
  std::string& out;
  void raw(std::string_view s) { out.append(s); }
  void num(double x) {
    if (!std::isfinite(x)) {
      out.append("null");
      return;
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::general, 7);
    out.append(buf, r.ptr);
  }
  void integer(long long x) {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    out.append(buf, r.ptr);
  }
  void boolean(bool b) { out.append(b ? "true" : "false"); }
  void str(const char* s) {
    out.push_back('"');
    for (const char* c = s; *c != 0; ++c) {
      if (*c == '"' || *c == '\\') out.push_back('\\');
      out.push_back(*c);
    }
    out.push_back('"');
  }
  void array(const double* x, int n) {
    out.push_back('[');
    for (int i = 0; i < n; ++i) {
      if (i > 0) out.push_back(',');
      num(x[i]);
    }
    out.push_back(']');
  }
  void key(const char* k) {
    out.push_back(',');
    str(k);
    out.push_back(':');
  }
  void pose(const Pose& p) {
    out.push_back('[');
    for (int i = 0; i < 3; ++i) {
      num(p.p[i]);
      out.push_back(',');
    }
    for (int i = 0; i < 4; ++i) {
      num(p.q[i]);
      if (i < 3) out.push_back(',');
    }
    out.push_back(']');
  }
};

const char* eventName(const control::Event& e) {
  switch (e.type) {
    case control::EventType::kSwitchMode: return control::toString(e.mode);
    case control::EventType::kPlayPrimitive: return "primitive";
    case control::EventType::kStop: return "stop";
    case control::EventType::kGrip: return e.grip ? "grip_close" : "grip_open";
  }
  return "unknown";
}

}  // namespace

void encodeSnapshot(const Snapshot& s, std::uint64_t seq, bool repeat, std::string& out) {
  Writer w{out};
  w.raw("{\"type\":\"state\",\"seq\":");
  w.integer(static_cast<long long>(seq));
  w.key("repeat");
  w.boolean(repeat);
  w.key("tick");
  w.integer(static_cast<long long>(s.tick));
  w.key("t");
  w.num(s.t);
  w.key("has_runtime");
  w.boolean(s.has_runtime);
  w.key("mode");
  w.str(s.has_runtime ? control::toString(s.mode) : "none");
  w.key("switching");
  w.boolean(s.switching);
  w.key("blend");
  w.num(s.blend);
  w.key("fallen");
  w.boolean(s.fallen);
  w.key("base");
  w.pose(s.base);
  w.key("joints");
  w.array(s.joints.data(), s.nj);
  w.key("com");
  w.array(s.com, 3);
  w.key("com_ref");
  w.array(s.com_ref, 3);
  w.key("zmp");
  w.array(s.zmp, 2);
  w.key("zmp_ref");
  w.array(s.zmp_ref, 2);
  w.key("contact");
  w.raw("[");
  w.boolean(s.contact[0]);
  w.raw(",");
  w.boolean(s.contact[1]);
  w.raw("]");
  w.key("cop_margin");
  w.num(s.cop_margin);
  w.key("support");
  w.raw("[");
  for (int i = 0; i < s.polygon_n; ++i) {
    if (i > 0) w.raw(",");
    w.array(s.polygon[i], 2);
  }
  w.raw("]");
  // [index, side, x, y, theta, t_start, t_end] per footstep, placed then planned.
  const auto steps = [&w](const char* key, const Footstep* f, int n) {
    w.key(key);
    w.raw("[");
    for (int i = 0; i < n; ++i) {
      if (i > 0) w.raw(",");
      w.raw("[");
      w.integer(f[i].index);
      w.raw(f[i].left ? ",\"left\"," : ",\"right\",");
      const double v[5] = {f[i].x, f[i].y, f[i].theta, f[i].t_start, f[i].t_end};
      for (int k = 0; k < 5; ++k) {
        if (k > 0) w.raw(",");
        w.num(v[k]);
      }
      w.raw("]");
    }
    w.raw("]");
  };
  steps("footsteps", s.steps.data(), s.steps_n);
  steps("planned_footsteps", s.planned.data(), s.planned_n);
  w.key("command");
  w.array(s.command, 3);
  w.key("device_ok");
  w.boolean(s.device_ok);
  w.key("events");
  w.raw("[");
  for (int i = 0; i < s.events_n; ++i) {
    if (i > 0) w.raw(",");
    w.str(eventName(s.events[static_cast<std::size_t>(i)]));
  }
  w.raw("]");
  w.key("switches");
  w.integer(s.switches_total);
  w.key("refused");
  w.integer(s.refused_total);
  w.key("refusals");
  w.raw("[");
  for (int i = 0; i < s.refusals_n; ++i) {
    const RefusedSwitch& r = s.refusals[static_cast<std::size_t>(i)];
    if (i > 0) w.raw(",");
    w.raw("{\"t\":");
    w.num(r.t);
    w.raw(",\"from\":");
    w.str(control::toString(r.from));
    w.raw(",\"to\":");
    w.str(control::toString(r.to));
    w.raw(",\"reason\":");
    w.str(r.reason);
    w.raw("}");
  }
  w.raw("]");
  w.key("timing");
  w.raw("{\"controller_s\":");
  w.num(s.controller_time);
  w.raw(",\"tick_wall_s\":");
  w.num(s.tick_wall);
  w.raw(",\"real_time_factor\":");
  w.num(s.real_time_factor);
  w.raw("}");
  const auto poses = [&w](const char* key, const Pose* p, int n) {
    w.key(key);
    w.raw("[");
    for (int i = 0; i < n; ++i) {
      if (i > 0) w.raw(",");
      w.pose(p[i]);
    }
    w.raw("]");
  };
  poses("links", s.links.data(), s.links_n);
  poses("objects", s.objects.data(), s.objects_n);
  w.raw("}");
}

MessageKind parseClientMessage(std::string_view text, const SceneInfo& scene, control::Event& out,
                               std::string& error) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    error = "expected a JSON object {\"type\":\"event\",\"event\":\"...\"}, got unparsable text of " +
            std::to_string(text.size()) + " bytes";
    return MessageKind::kBadJson;
  }
  if (!j.is_object() || !j.contains("type") || !j["type"].is_string() || j["type"] != "event" ||
      !j.contains("event") || !j["event"].is_string()) {
    error = "expected {\"type\":\"event\",\"event\":\"...\"}, got " + j.dump().substr(0, 120);
    return MessageKind::kBadJson;
  }
  const std::string name = j["event"].get<std::string>();
  input::EventSpec spec;
  if (!input::parseEventSpec(name, spec, error)) return MessageKind::kUnknownEvent;
  if (!input::resolveEvent(spec, scene.primitives, out, error)) return MessageKind::kUnknownEvent;
  if (!scene.accepts_events) {
    error = "event '" + name + "' refused: " + scene.events_refused_reason;
    return MessageKind::kNotAccepted;
  }
  return MessageKind::kEvent;
}

std::string defaultWebRoot() {
  if (const char* env = std::getenv("LOCOMAN_CONSOLE_WEB"); env != nullptr && *env != 0) return env;
  return LOCOMAN_CONSOLE_WEB_ROOT;
}

ServerSettings parseConsoleEndpoint(const std::string& text) {
  ServerSettings s;
  const auto colon = text.rfind(':');
  const std::string addr = colon == std::string::npos ? text : text.substr(0, colon);
  if (!addr.empty()) s.address = addr;
  if (colon != std::string::npos) {
    const std::string port = text.substr(colon + 1);
    unsigned value = 0;
    const auto r = std::from_chars(port.data(), port.data() + port.size(), value);
    if (port.empty() || r.ec != std::errc() || r.ptr != port.data() + port.size() || value > 65535) {
      throw ConfigError("--console", 0, "", "expected ADDR:PORT with a port 0-65535, got '" + text + "'");
    }
    s.port = static_cast<std::uint16_t>(value);
  }
  int dots = 0;
  for (char c : s.address) {
    if (c == '.') ++dots;
    else if (c < '0' || c > '9') dots = -100;
  }
  if (dots != 3) throw ConfigError("--console", 0, "", "expected an IPv4 address A.B.C.D, got '" + s.address + "'");
  return s;
}

}  // namespace locoman::console

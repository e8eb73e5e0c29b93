// The scene message: the URDF's visual shapes (read here with TinyXML2, so that the page needs no URDF parser), the
// links whose poses each state message carries, the scene's boxes, the soles and the head camera's frame.
#include <tinyxml2.h>

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "locoman/console/console.hpp"
#include "locoman/core/error.hpp"
#include "locoman/sim/simulator.hpp"

namespace locoman::console {

namespace {

bool readVector(const char* text, int n, double* out) {
  if (text == nullptr) return false;
  std::istringstream in(text);
  for (int i = 0; i < n; ++i) {
    if (!(in >> out[i])) return false;
  }
  return true;
}

}  // namespace

std::vector<LinkShape> readVisualShapes(const std::string& urdf_path) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(urdf_path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw ModelError("console: cannot read the URDF '" + urdf_path + "': " + doc.ErrorStr());
  }
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) throw ModelError("console: '" + urdf_path + "' has no <robot> element");
  std::map<std::string, Eigen::Vector4d> materials;
  for (const auto* m = robot->FirstChildElement("material"); m != nullptr; m = m->NextSiblingElement("material")) {
    Eigen::Vector4d c;
    const auto* color = m->FirstChildElement("color");
    if (m->Attribute("name") != nullptr && color != nullptr && readVector(color->Attribute("rgba"), 4, c.data())) {
      materials[m->Attribute("name")] = c;
    }
  }
  std::vector<LinkShape> out;
  for (const auto* link = robot->FirstChildElement("link"); link != nullptr;
       link = link->NextSiblingElement("link")) {
    const char* name = link->Attribute("name");
    if (name == nullptr) continue;
    for (const auto* vis = link->FirstChildElement("visual"); vis != nullptr;
         vis = vis->NextSiblingElement("visual")) {
      LinkShape s;
      s.link = name;
      if (const auto* o = vis->FirstChildElement("origin")) {
        if (o->Attribute("xyz") != nullptr && !readVector(o->Attribute("xyz"), 3, s.xyz.data())) {
          throw ModelError("console: " + urdf_path + ": link '" + s.link + "': bad visual origin xyz");
        }
        if (o->Attribute("rpy") != nullptr && !readVector(o->Attribute("rpy"), 3, s.rpy.data())) {
          throw ModelError("console: " + urdf_path + ": link '" + s.link + "': bad visual origin rpy");
        }
      }
      const auto* g = vis->FirstChildElement("geometry");
      if (g == nullptr) continue;
      bool ok = false;
      if (const auto* b = g->FirstChildElement("box")) {
        s.kind = LinkShape::Kind::kBox;
        ok = readVector(b->Attribute("size"), 3, s.size.data());
      } else if (const auto* c = g->FirstChildElement("cylinder")) {
        s.kind = LinkShape::Kind::kCylinder;
        ok = c->QueryDoubleAttribute("radius", &s.size.x()) == tinyxml2::XML_SUCCESS &&
             c->QueryDoubleAttribute("length", &s.size.y()) == tinyxml2::XML_SUCCESS;
      } else if (const auto* sp = g->FirstChildElement("sphere")) {
        s.kind = LinkShape::Kind::kSphere;
        ok = sp->QueryDoubleAttribute("radius", &s.size.x()) == tinyxml2::XML_SUCCESS;
      } else if (const auto* m = g->FirstChildElement("mesh")) {
        s.kind = LinkShape::Kind::kMesh;
        ok = m->Attribute("filename") != nullptr;
        if (ok) s.mesh = m->Attribute("filename");
      }
      if (!ok) throw ModelError("console: " + urdf_path + ": link '" + s.link + "': unreadable visual geometry");
      if (const auto* mat = vis->FirstChildElement("material")) {
        const auto* color = mat->FirstChildElement("color");
        if (color != nullptr) {
          readVector(color->Attribute("rgba"), 4, s.rgba.data());
        } else if (mat->Attribute("name") != nullptr) {
          const auto it = materials.find(mat->Attribute("name"));
          if (it != materials.end()) s.rgba = it->second;
        }
      }
      out.push_back(s);
    }
  }
  return out;
}

SceneInfo buildScene(const model::RobotModel& model, const SceneOptions& options) {
  SceneInfo info;
  info.sole = options.sole;
  info.primitives = options.primitives;
  info.accepts_events = options.accepts_events;
  info.events_refused_reason = options.events_refused_reason;
  info.left_sole = model.frameId(options.frames.left_sole);
  info.right_sole = model.frameId(options.frames.right_sole);
  info.head = options.frames.head.empty() ? -1 : model.frameId(options.frames.head);
  const std::vector<LinkShape> shapes = readVisualShapes(model.urdfPath());
  using nlohmann::json;
  std::map<std::string, int> link_index;
  json links = json::array();
  json jshapes = json::array();
  auto linkIndex = [&](const std::string& name) {
    const auto it = link_index.find(name);
    if (it != link_index.end()) return it->second;
    if (static_cast<int>(info.link_frames.size()) >= kMaxLinks) {
      throw ModelError("console: the URDF has more than " + std::to_string(kMaxLinks) + " links with visuals");
    }
    info.link_frames.push_back(model.frameId(name));
    links.push_back(name);
    const int k = static_cast<int>(info.link_frames.size()) - 1;
    link_index[name] = k;
    return k;
  };
  for (const LinkShape& s : shapes) {
    json j;
    j["link"] = linkIndex(s.link);
    switch (s.kind) {
      case LinkShape::Kind::kBox: j["kind"] = "box"; j["size"] = {s.size.x(), s.size.y(), s.size.z()}; break;
      case LinkShape::Kind::kCylinder: j["kind"] = "cylinder"; j["radius"] = s.size.x(); j["length"] = s.size.y(); break;
      case LinkShape::Kind::kSphere: j["kind"] = "sphere"; j["radius"] = s.size.x(); break;
      case LinkShape::Kind::kMesh: j["kind"] = "mesh"; j["mesh"] = s.mesh; break;
    }
    j["xyz"] = {s.xyz.x(), s.xyz.y(), s.xyz.z()};
    j["rpy"] = {s.rpy.x(), s.rpy.y(), s.rpy.z()};
    j["rgba"] = {s.rgba[0], s.rgba[1], s.rgba[2], s.rgba[3]};
    jshapes.push_back(j);
  }
  const int head_link = info.head >= 0 ? linkIndex(model.frameName(info.head)) : -1;
  json objects = json::array();
  if (options.objects != nullptr) {
    if (static_cast<int>(options.objects->size()) > kMaxObjects) {
      throw ModelError("console: more than " + std::to_string(kMaxObjects) + " scene objects");
    }
    for (const sim::SceneBox& b : *options.objects) {
      objects.push_back({{"name", b.name}, {"size", {b.size.x(), b.size.y(), b.size.z()}}, {"fixed", b.mass <= 0.0}});
    }
  }
  json scene = {{"type", "scene"},
                {"command", options.command},
                {"robot", model.name()},
                {"joints", model.jointNames()},
                {"links", links},
                {"shapes", jshapes},
                {"head_link", head_link},
                {"sole", {{"length", options.sole.length}, {"width", options.sole.width}}},
                {"objects", objects},
                {"primitives", options.primitives},
                {"accepts_events", options.accepts_events},
                {"events_refused_reason", options.events_refused_reason}};
  info.json = scene.dump();
  return info;
}

}  // namespace locoman::console

#include "locoman/mocap/mvnx_reader.hpp"

#include <tinyxml2.h>

#include <array>
#include <charconv>
#include <cmath>
#include <numbers>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "mocap/text_parse.hpp"

namespace locoman::mocap {

namespace {

using tinyxml2::XMLElement;

class MvnxParser {
 public:
  explicit MvnxParser(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const XMLElement* e, const std::string& msg) const {
    throw ParseError(file_, e != nullptr ? e->GetLineNum() : 0, msg);
  }

  const XMLElement* child(const XMLElement* e, const char* name) const {
    const XMLElement* c = e->FirstChildElement(name);
    if (c == nullptr)
      fail(e, "<" + std::string(e->Name()) + ">: missing child element <" + name + ">");
    return c;
  }

  std::string attribute(const XMLElement* e, const char* name) const {
    const char* v = e->Attribute(name);
    if (v == nullptr) fail(e, "<" + std::string(e->Name()) + ">: missing attribute '" + name + "'");
    return v;
  }

  double number(const XMLElement* e, const char* name) const {
    const std::string text = attribute(e, name);
    double v = 0.0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(v)) {
      fail(e, "<" + std::string(e->Name()) + "> attribute '" + name +
                  "': expected a finite number, found '" + text + "'");
    }
    return v;
  }

  /// Reads exactly n numbers from an element's text.
  void numbers(const XMLElement* e, int n, double* out, const std::string& where) const {
    const char* text = e->GetText();
    detail::FieldReader r(text != nullptr ? std::string_view(text) : std::string_view());
    const int found = r.count();
    if (found != n) {
      fail(e, where + " <" + e->Name() + ">: expected " + std::to_string(n) + " values, found " +
                  std::to_string(found));
    }
    detail::FieldError err;
    for (int i = 0; i < n; ++i) {
      if (!r.next(out[i], err))
        fail(e, where + " <" + e->Name() + "> value " + std::to_string(i + 1) + ": " + err.message);
    }
  }

  MvnxFile parseFile() {
    checkFileSize(file_, kMaxMvnxBytes, "the MVNX file");
    tinyxml2::XMLDocument doc;
    const tinyxml2::XMLError rc = doc.LoadFile(file_.c_str());
    if (rc == tinyxml2::XML_ERROR_FILE_NOT_FOUND ||
        rc == tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED) {
      throw ParseError(file_, 0, "cannot open the MVNX file");
    }
    return parse(doc, rc);
  }

  MvnxFile parseText(std::string_view text) {
    tinyxml2::XMLDocument doc;
    const tinyxml2::XMLError rc = doc.Parse(text.data(), text.size());
    return parse(doc, rc);
  }

 private:
  /// The document as tinyxml2 parsed it (from the file, or from memory: the same parser).
  MvnxFile parse(const tinyxml2::XMLDocument& doc, tinyxml2::XMLError rc) {
    if (rc != tinyxml2::XML_SUCCESS) {
      throw ParseError(file_, doc.ErrorLineNum(), std::string("XML error: ") + doc.ErrorStr());
    }
    const XMLElement* root = doc.RootElement();
    if (root == nullptr || std::string(root->Name()) != "mvnx") {
      fail(root, "expected the root element <mvnx>, found <" +
                     std::string(root ? root->Name() : "") + ">");
    }
    MvnxFile out;
    out.version = static_cast<int>(number(root, "version"));
    if (out.version != 3 && out.version != 4) {
      fail(root, "<mvnx> version: expected 3 or 4, found " + attribute(root, "version"));
    }
    if (const XMLElement* mvn = root->FirstChildElement("mvn");
        mvn != nullptr && mvn->Attribute("version")) {
      out.mvn_version = mvn->Attribute("version");
    }
    const XMLElement* subject = child(root, "subject");
    out.frame_rate = number(subject, "frameRate");
    if (!(out.frame_rate > 0.0))
      fail(subject, "<subject> frameRate: expected > 0, found " + attribute(subject, "frameRate"));
    if (const char* c = subject->Attribute("configuration")) out.configuration = c;

    readSegments(child(subject, "segments"));
    readJoints(child(subject, "joints"));
    if (const XMLElement* fc = subject->FirstChildElement("footContactDefinition")) {
      for (const XMLElement* d = fc->FirstChildElement("contactDefinition"); d;
           d = d->NextSiblingElement("contactDefinition")) {
        out.foot_contact_labels.push_back(attribute(d, "label"));
      }
    }
    const XMLElement* frames = child(subject, "frames");
    int n = 0;
    for (const XMLElement* f = frames->FirstChildElement("frame"); f;
         f = f->NextSiblingElement("frame")) {
      const std::string type = attribute(f, "type");
      HumanSample s;
      const std::string where = "frame " + std::to_string(n) + " (type " + type + ")";
      ++n;
      readPose(f, s, where);
      if (type != "normal") {
        out.reference_types.push_back(type);
        out.reference_frames.push_back(s);
        continue;
      }
      s.t = 1e-3 * number(f, "time");
      if (!out.frames.empty() && !(s.t > out.frames.back().t)) {
        fail(f, where + " time: expected > " + std::to_string(out.frames.back().t * 1e3) +
                    " ms, found " + attribute(f, "time"));
      }
      out.frame_index.push_back(static_cast<int>(number(f, "index")));
      out.frame_ms.push_back(static_cast<std::int64_t>(number(f, "ms")));
      if (const XMLElement* ja = f->FirstChildElement("jointAngle")) {
        std::array<double, 3 * kNumJoints> v{};
        numbers(ja, 3 * kNumJoints, v.data(), where);
        for (int j = 0; j < kNumJoints; ++j) {
          const int k = joint_slot_[static_cast<std::size_t>(j)];
          s.joint_angles[static_cast<std::size_t>(k)] =
              (std::numbers::pi / 180.0) * Eigen::Vector3d(v[3 * j], v[3 * j + 1], v[3 * j + 2]);
        }
        s.has_joint_angles = true;
      }
      if (const XMLElement* com = f->FirstChildElement("centerOfMass")) {
        numbers(com, 3, s.com.data(), where);
        s.has_com = true;
      }
      if (const XMLElement* fc = f->FirstChildElement("footContacts")) {
        const int m = static_cast<int>(out.foot_contact_labels.size());
        if (m == 0) fail(fc, where + " <footContacts> without a <footContactDefinition>");
        std::vector<double> v(static_cast<std::size_t>(m));
        numbers(fc, m, v.data(), where);
        for (int i = 0; i < m; ++i) {
          const double c = v[static_cast<std::size_t>(i)];
          if (c != 0.0 && c != 1.0)
            fail(fc, where + " <footContacts>: expected 0 or 1, found " + std::to_string(c));
          const std::string& label = out.foot_contact_labels[static_cast<std::size_t>(i)];
          if (label.rfind("LeftFoot", 0) == 0)
            s.left_foot_contact = s.left_foot_contact || c == 1.0;
          if (label.rfind("RightFoot", 0) == 0)
            s.right_foot_contact = s.right_foot_contact || c == 1.0;
        }
        s.has_foot_contacts = true;
      }
      out.frames.push_back(s);
    }
    if (out.frames.empty())
      fail(frames, "<frames>: expected at least one frame of type \"normal\", found none");
    return out;
  }

 private:
  void readSegments(const XMLElement* segments) {
    int n = 0;
    segment_slot_.fill(-1);
    std::array<bool, kNumSegments> seen{};
    for (const XMLElement* s = segments->FirstChildElement("segment"); s;
         s = s->NextSiblingElement("segment")) {
      if (n >= kNumSegments) fail(s, "<segments>: expected 23 MVN segments, found more");
      const std::string label = attribute(s, "label");
      int k = -1;
      for (int i = 0; i < kNumSegments; ++i) {
        if (kSegmentNames[static_cast<std::size_t>(i)] == label) k = i;
      }
      if (k < 0 || seen[static_cast<std::size_t>(k)]) {
        fail(s, "<segment> label: expected one of the 23 MVN segment names (once each), found '" +
                    label + "'");
      }
      seen[static_cast<std::size_t>(k)] = true;
      segment_slot_[static_cast<std::size_t>(n++)] = k;
    }
    if (n != kNumSegments)
      fail(segments, "<segments>: expected 23 MVN segments, found " + std::to_string(n));
  }

  void readJoints(const XMLElement* joints) {
    int n = 0;
    std::array<bool, kNumJoints> seen{};
    for (const XMLElement* j = joints->FirstChildElement("joint"); j;
         j = j->NextSiblingElement("joint")) {
      if (n >= kNumJoints) fail(j, "<joints>: expected 22 MVN joints, found more");
      std::string label = attribute(j, "label");
      if (label == "jRightC7Shoulder") label = "jRightT4Shoulder";  // MVNX 3 name
      if (label == "jLeftC7Shoulder") label = "jLeftT4Shoulder";
      int k = -1;
      for (int i = 0; i < kNumJoints; ++i) {
        if (kJointNames[static_cast<std::size_t>(i)] == label) k = i;
      }
      if (k < 0 || seen[static_cast<std::size_t>(k)]) {
        fail(j, "<joint> label: expected one of the 22 MVN joint names (once each), found '" +
                    label + "'");
      }
      seen[static_cast<std::size_t>(k)] = true;
      joint_slot_[static_cast<std::size_t>(n++)] = k;
    }
    if (n != kNumJoints)
      fail(joints, "<joints>: expected 22 MVN joints, found " + std::to_string(n));
  }

  void readPose(const XMLElement* f, HumanSample& s, const std::string& where) const {
    const XMLElement* o = f->FirstChildElement("orientation");
    const XMLElement* p = f->FirstChildElement("position");
    if (o == nullptr && p == nullptr) return;
    if (o == nullptr || p == nullptr)
      fail(f, where + ": expected both <orientation> and <position>, found one");
    std::array<double, 4 * kNumSegments> q{};
    std::array<double, 3 * kNumSegments> x{};
    numbers(o, 4 * kNumSegments, q.data(), where);
    numbers(p, 3 * kNumSegments, x.data(), where);
    for (int i = 0; i < kNumSegments; ++i) {
      const auto k = static_cast<std::size_t>(segment_slot_[static_cast<std::size_t>(i)]);
      Eigen::Quaterniond qi(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
      const double norm = qi.norm();
      if (!(norm > 0.9 && norm < 1.1)) {
        fail(o, where + " <orientation> of " + std::string(kSegmentNames[k]) +
                    ": expected a unit quaternion, found norm " + std::to_string(norm));
      }
      s.segment_orientation[k] = qi.normalized();
      s.segment_position[k] = Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    }
    s.has_segment_poses = true;
  }

  std::string file_;
  std::array<int, kNumSegments> segment_slot_{};
  std::array<int, kNumJoints> joint_slot_{};
};

}  // namespace

MvnxFile readMvnx(const std::filesystem::path& file) { return MvnxParser(file.string()).parseFile(); }

MvnxFile parseMvnx(std::string_view text, const std::string& file) { return MvnxParser(file).parseText(text); }

}  // namespace locoman::mocap

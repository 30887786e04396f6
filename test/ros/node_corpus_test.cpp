// The corpus of bad inputs through the running node (test/ros/node_corpus.test starts three
// organ_model_node processes on test/ros/node_corpus.yaml, differing only by their limits).
//
// Every entry of test/corpus/manifest.tsv whose input can reach the node is sent to it (see
// routesFor(): mesh files through ~reconstruct's mesh_uri and, read here, as mesh messages;
// RTSTRUCT files with their ROI; layer files as layers_yaml; saved models wrapped in a world file
// through ~load_model; shape specs polygonised and sent as mesh messages with the precision of
// the entry), then the node-only cases (path security, unknown names, NaN in every numeric field
// of every request, out-of-range values, the subscribed topics). Each call must answer the exact
// code and a message naming the defect; afterwards the node is up, and the model it publishes on
// ~particles (checksum of the cloud's bytes) and answers on ~get_model_info (every state and
// report, byte for byte) is the one from before the call. The nodes are paused for this, so that
// the model does not move; publishing goes on while paused.
//
// Every message the nodes publish during the run is checked for NaN/Inf (node_probe.hpp).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sys/stat.h>
#include <unistd.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "../unit/corpus_inputs.hpp"
#include "node_probe.hpp"
#include "particle_organ_model/AddParticles.h"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/LoadModel.h"
#include "particle_organ_model/NamedMesh.h"
#include "particle_organ_model/NamedPoseArray.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/ReconstructionReport.h"
#include "particle_organ_model/RemoveParticles.h"
#include "particle_organ_model/RespirationSample.h"
#include "particle_organ_model/SaveModel.h"
#include "particle_organ_model/SetObstacleMotion.h"
#include "particle_organ_model/SetRespiration.h"
#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/Trigger.h"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"
#include "particle_organ_model/ros/node_options.hpp"

namespace pom = particle_organ_model;
namespace pc = pom_corpus;
namespace fs = std::filesystem;
using node_probe::call;
using node_probe::Latest;

namespace {

const std::string kOrgan = "blob";  // the organ every bad input is sent to
const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// The nodes under test

/// A node and the limits it was started with (read back from the parameter server).
struct NodeUnderTest {
  std::string name;  ///< "/organ_model"
  std::int64_t max_request_triangles = 0, max_file_bytes = 0, max_particles = 0;
  std::vector<std::string> mesh_dirs, model_dirs;
  std::unique_ptr<Latest<sensor_msgs::PointCloud2>> cloud;
  std::unique_ptr<Latest<pom::ReconstructionReport>> reports;
  // The model before the call under test.
  std::uint64_t cloud_hash = 0;
  std::size_t cloud_points = 0;
  std::vector<std::uint8_t> info;

  /// Number of limits that differ from the node's defaults.
  int nonDefaultLimits() const {
    const particle_organ_model_ros::NodeOptions d;
    return (max_request_triangles != d.max_request_triangles) +
           (max_file_bytes != d.max_file_bytes) + (max_particles != d.max_particles);
  }
};

struct Suite {
  std::string work_dir;  ///< allowed for meshes (and its models/ for models); generated inputs
  std::vector<NodeUnderTest> nodes;
  std::unique_ptr<node_probe::NonFiniteWatch> watch;
  std::string world_magic;  ///< first 8 bytes of a saved world file
};
Suite* g_suite = nullptr;

std::string genDir() { return g_suite->work_dir + "/gen"; }
std::string modelDir() { return g_suite->work_dir + "/models"; }
NodeUnderTest& mainNode() { return g_suite->nodes.front(); }

std::vector<std::uint8_t> serialized(const pom::GetModelInfo::Response& r) {
  pom::GetModelInfo::Response c = r;
  c.message.clear();
  std::vector<std::uint8_t> b(ros::serialization::serializationLength(c));
  ros::serialization::OStream out(b.data(), static_cast<std::uint32_t>(b.size()));
  ros::serialization::serialize(out, c);
  return b;
}

/// Records the model the node publishes and answers now (the reference for "unchanged").
void takeBaseline(NodeUnderTest& n) {
  const auto info = call<pom::GetModelInfo>(n.name, "get_model_info");
  ASSERT_EQ(pom::StatusCode::OK, info.response.code) << info.response.message;
  ASSERT_TRUE(info.response.paused) << n.name << " must be paused for the corpus";
  n.info = serialized(info.response);
  const auto c = n.cloud->waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c) << n.name << ": no ~particles";
  n.cloud_hash = node_probe::fnv1a(c->data);
  n.cloud_points = static_cast<std::size_t>(c->width) * c->height;
}

/// The node is up, answers, and publishes the model of the baseline (bitwise), after `what`.
void expectUnchanged(NodeUnderTest& n, const std::string& what) {
  const auto info = call<pom::GetModelInfo>(n.name, "get_model_info");
  EXPECT_EQ(pom::StatusCode::OK, info.response.code) << what << ": " << info.response.message;
  EXPECT_TRUE(serialized(info.response) == n.info)
      << what << ": ~get_model_info differs from before the call (states or reports changed)";
  const auto c = n.cloud->waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c) << what << ": ~particles no longer published";
  EXPECT_EQ(n.cloud_points, static_cast<std::size_t>(c->width) * c->height) << what;
  EXPECT_EQ(n.cloud_hash, node_probe::fnv1a(c->data))
      << what << ": the published particle cloud changed";
}

void expectNothingNonFinite(const std::string& when) {
  const auto bad = g_suite->watch->violations();
  EXPECT_TRUE(bad.empty()) << when << ": a published message holds NaN/Inf:\n  "
                           << (bad.empty() ? "" : bad.front()) << " (" << bad.size() << " in all)";
}

// ---------------------------------------------------------------------------------------------
// Inputs

using node_probe::icosphere;

shape_msgs::Mesh blobSphere() { return icosphere(0.02, Eigen::Vector3d(0, 0, 0.25)); }

/// Adds a triangle soup to a mesh message, welding bitwise-equal vertices (as a segmentation
/// export would give it); NaN coordinates never compare equal and stay apart.
struct MeshBuilder {
  shape_msgs::Mesh mesh;
  std::map<std::array<double, 3>, std::uint32_t> index;
  bool non_finite = false;
  std::uint32_t vertex(double x, double y, double z) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) non_finite = true;
    const std::array<double, 3> k = {x, y, z};
    const bool weldable = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
    if (weldable) {
      const auto it = index.find(k);
      if (it != index.end()) return it->second;
    }
    geometry_msgs::Point p;
    p.x = x;
    p.y = y;
    p.z = z;
    mesh.vertices.push_back(p);
    const auto i = static_cast<std::uint32_t>(mesh.vertices.size() - 1);
    if (weldable) index[k] = i;
    return i;
  }
  void triangle(const std::array<std::array<double, 3>, 3>& t) {
    shape_msgs::MeshTriangle mt;
    for (int k = 0; k < 3; ++k) mt.vertex_indices[k] = vertex(t[k][0], t[k][1], t[k][2]);
    mesh.triangles.push_back(mt);
  }
};

/// Reads an STL file completely (binary: the size matches the count; ASCII: every facet has three
/// vertices and the solid ends), independently of the node's loader. False when it cannot: such
/// a file reaches the node only as a file.
bool readStlCompletely(const std::string& path, MeshBuilder* out) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  const std::string b = pc::readFile(path);
  if (b.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, b.data() + 80, 4);
    if (b.size() == 84 + 50ull * n && n > 0) {
      for (std::uint32_t i = 0; i < n; ++i) {
        std::array<std::array<double, 3>, 3> t;
        for (int v = 0; v < 3; ++v) {
          for (int k = 0; k < 3; ++k) {
            float f;
            std::memcpy(&f, b.data() + 84 + 50 * i + 12 + 12 * v + 4 * k, 4);
            t[v][k] = f;
          }
        }
        out->triangle(t);
      }
      return true;
    }
  }
  if (b.rfind("solid", 0) != 0) return false;
  std::istringstream in(b);
  std::string w;
  std::vector<std::array<double, 3>> verts;
  bool ended = false;
  while (in >> w) {
    if (w == "vertex") {
      std::array<double, 3> p;
      std::string s[3];
      in >> s[0] >> s[1] >> s[2];
      for (int k = 0; k < 3; ++k) {
        char* stop = nullptr;
        p[k] = std::strtod(s[k].c_str(), &stop);
        if (s[k].empty() || *stop != '\0') return false;
      }
      verts.push_back(p);
    } else if (w == "endfacet") {
      if (verts.size() != 3) return false;
      out->triangle({verts[0], verts[1], verts[2]});
      verts.clear();
    } else if (w == "endsolid") {
      ended = true;
      break;
    }
  }
  return ended && verts.empty() && !out->mesh.triangles.empty();
}

/// A polygonised shape spec [m] (the shape's own toMesh, about 24 cells along its largest side).
shape_msgs::Mesh polygonised(const std::string& spec) {
  const auto shape = particle_organ_model::core::parseShape(spec);
  const auto box = shape->bounds();
  const double size = (box.max - box.min).maxCoeff();
  const auto m = shape->toMesh(size / 24.0);
  shape_msgs::Mesh out;
  for (const auto& v : m.vertices) {
    geometry_msgs::Point p;
    p.x = v.x();
    p.y = v.y();
    p.z = v.z();
    out.vertices.push_back(p);
  }
  for (const auto& t : m.triangles) {
    shape_msgs::MeshTriangle mt;
    for (int k = 0; k < 3; ++k) mt.vertex_indices[k] = static_cast<std::uint32_t>(t[k]);
    out.triangles.push_back(mt);
  }
  return out;
}

/// The path a manifest input stands for, as the node is given it.
std::string corpusPath(const pc::Entry& e) {
  if (e.input.rfind("gen:", 0) == 0) return genDir() + "/" + e.input.substr(4);
  if (!e.input.empty() && e.input[0] == '/') return e.input;
  return pc::kCorpusDir + "/" + e.input;
}

/// The text a shape-spec input stands for.
std::string inputText(const pc::Entry& e) {
  if (e.input == "<empty>") return "";
  if (e.input.rfind("gen:", 0) == 0) return pc::readFile(corpusPath(e));
  return e.input;
}

/// A saved model (the format of core/recon/model_io.hpp) as a world file of one organ (the format
/// of World::save: magic, version 1, organ count, then name and model bytes per organ).
std::string worldFileOf(const std::string& model_bytes, const std::string& organ) {
  std::string w = g_suite->world_magic;
  pc::put(&w, static_cast<std::uint32_t>(1));
  pc::put(&w, static_cast<std::uint32_t>(1));
  pc::put(&w, static_cast<std::uint32_t>(organ.size()));
  w += organ;
  pc::put(&w, static_cast<std::uint64_t>(model_bytes.size()));
  return w + model_bytes;
}

bool inside(const std::string& path, const std::vector<std::string>& dirs) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(path, ec);
  for (const auto& d : dirs) {
    const fs::path c = fs::weakly_canonical(d, ec);
    const std::string ps = p.string(), cs = c.string();
    if (ps.size() > cs.size() && ps.compare(0, cs.size(), cs) == 0 && ps[cs.size()] == '/')
      return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Routes: how a manifest entry reaches the node

struct Answer {
  std::string code;  ///< errorCodeName of the answer's code
  std::string message;
};

template <typename Res>
Answer answerOf(const Res& r) {
  return {particle_organ_model::core::errorCodeName(
              static_cast<particle_organ_model::core::ErrorCode>(r.code)),
          r.message};
}

struct Route {
  std::string name;  ///< "file", "message", "layers_yaml", "load_model"
  NodeUnderTest* node = nullptr;
  std::function<Answer()> run;
  std::string expect, message;  ///< the node's expected outcome
};

/// Where the node's outcome differs from the core's by design (everything else is derived from
/// the manifest): id -> {code, message substring, why}.
const std::map<std::string, std::array<std::string, 3>>& nodeOverrides() {
  static const std::map<std::string, std::array<std::string, 3>> o = {
      {"recon_negative_precision",
       {"INVALID_ARGUMENT", "precision must be finite and >= 0",
        "a request field out of range is INVALID_ARGUMENT; the core's CONFIG_ERROR is for an "
        "options struct"}},
  };
  static const std::map<std::string, std::array<std::string, 3>> with_rtstruct = [] {
    auto all = o;
    // Accepted RTSTRUCTs: the core entry names the contour count, the node answers with the
    // organ it built.
    for (const char* id :
         {"rtstruct_keyhole_ring", "rtstruct_keyhole_two_holes", "rtstruct_touching_lobes",
          "rtstruct_shared_side", "rtstruct_open_planar_ignored"}) {
      all[id] = {"OK", "-", "the node's answer names the organ, not the contour count"};
    }
    return all;
  }();
  return with_rtstruct;
}

/// The node whose limits equal the entry's limit arguments (among those, the one with the fewest
/// non-default limits: an entry without limit arguments goes to a node with the defaults); null
/// when none does.
NodeUnderTest* nodeFor(const std::map<std::string, std::string>& kv, std::string* why) {
  NodeUnderTest* best = nullptr;
  const particle_organ_model_ros::NodeOptions d;
  for (auto& n : g_suite->nodes) {
    auto want = [&](const char* key, std::int64_t def) {
      return kv.count(key) ? std::stoll(kv.at(key)) : def;
    };
    if (n.max_request_triangles != want("max_triangles", n.max_request_triangles)) continue;
    if (n.max_file_bytes != want("max_bytes", n.max_file_bytes)) continue;
    if (n.max_particles != want("max_particles", n.max_particles)) continue;
    if (!best || n.nonDefaultLimits() < best->nonDefaultLimits()) best = &n;
  }
  if (!best) *why = "no node under test is configured with these limits";
  return best;
}

/// Every way the entry reaches a node, with the outcome expected there; empty with `why` set
/// when the entry cannot reach the node.
std::vector<Route> routesFor(const pc::Entry& e, std::string* why) {
  std::vector<Route> routes;
  const bool file_entry = e.entry == "mesh" || e.entry == "mesh_plausible" ||
                          e.entry == "rtstruct" || e.entry == "model";
  const bool shape_entry = e.entry == "recon" || e.entry == "plausible";
  if (!file_entry && !shape_entry && e.entry != "layers") {
    static const std::map<std::string, std::string> reasons = {
        {"scene",
         "a patient config is read once at start (bad_config.test covers the node's start)"},
        {"shape", "the node parses shape specs only in its patient config, never from a request"},
        {"inspect", "organ_tool only; its inputs are the mesh entries'"},
        {"reconstruct", "organ_tool only; its inputs are the mesh and recon entries'"},
        {"simulate", "organ_tool only (a scene)"},
    };
    const auto it = reasons.find(e.entry);
    *why = it != reasons.end() ? it->second : "entry point '" + e.entry + "' has no node route";
    return {};
  }
  const auto kv = pc::keyValues(e.args);
  for (const auto& [k, v] : kv) {
    static const std::set<std::string> known = {"units",     "max_triangles", "max_bytes",
                                                "precision", "max_particles", "roi"};
    if (!known.count(k)) {
      // Reported as skipped with the reason (main stays green when the corpus grows first).
      *why = "the argument '" + k + "' has no node mapping yet (add it to routesFor)";
      return {};
    }
  }
  NodeUnderTest* node = nodeFor(kv, why);
  if (!node) return {};
  const std::string expect0 = nodeOverrides().count(e.id) ? nodeOverrides().at(e.id)[0] : e.expect;
  const std::string message0 =
      nodeOverrides().count(e.id) ? nodeOverrides().at(e.id)[1] : e.message;
  const std::string units = kv.count("units") ? kv.at("units") : "";
  const double precision = kv.count("precision") ? std::stod(kv.at("precision")) : 0.0;

  if (file_entry) {
    const bool is_model = e.entry == "model";
    std::string path = corpusPath(e);
    if (is_model) {
      // The model's bytes wrapped into a world file of the organ, in an allowed model directory.
      const std::string base = e.input.rfind("gen:", 0) == 0 ? e.input.substr(4) : e.input;
      const std::string dest = modelDir() + "/" + fs::path(base).filename().string();
      std::error_code ec;
      if (e.input[0] != '/' && fs::is_directory(path, ec)) {
        fs::create_directories(dest, ec);
        path = dest;
      } else if (e.input[0] != '/' && fs::is_regular_file(path, ec)) {
        pc::writeFile(dest, worldFileOf(pc::readFile(path), kOrgan));
        path = dest;
      } else if (e.input[0] != '/') {
        path = modelDir() + "/" + e.input;  // does not exist
      }
    }
    Route r;
    r.name = is_model ? "load_model" : "file";
    r.node = node;
    r.expect = expect0;
    r.message = message0;
    const auto& dirs = is_model ? node->model_dirs : node->mesh_dirs;
    std::error_code ec;
    if (!inside(path, dirs)) {
      r.expect = "ACCESS_DENIED";  // path security comes first
      r.message = "outside the allowed directories";
    } else if (fs::exists(path, ec) && !fs::is_regular_file(path, ec)) {
      r.expect = "ACCESS_DENIED";
      r.message = "not a regular file";
    }
    const std::string name = node->name;
    const std::string roi = kv.count("roi") ? kv.at("roi") : "";
    if (is_model) {
      r.run = [name, path] {
        pom::LoadModel s;
        s.request.path = path;
        return answerOf(call(name, "load_model", s).response);
      };
    } else {
      r.run = [name, path, units, precision, roi] {
        pom::Reconstruct s;
        s.request.organ = kOrgan;
        s.request.mesh_uri = path;
        s.request.units = units;
        s.request.precision = precision;
        s.request.roi = roi;
        // The corpus' meshes are about other defects than their size relative to blob's
        // (node_reliability_test covers the volume check).
        s.request.volume_change_intended = true;
        return answerOf(call(name, "reconstruct", s).response);
      };
    }
    routes.push_back(r);
  }

  // A mesh file that can be read completely also goes as a mesh message (unless the entry is
  // about the file's size, which a message does not have).
  if ((e.entry == "mesh" || e.entry == "mesh_plausible") && !kv.count("max_bytes")) {
    auto b = std::make_shared<MeshBuilder>();
    if (readStlCompletely(corpusPath(e), b.get())) {
      Route r;
      r.name = "message";
      r.node = node;
      r.expect = expect0;
      r.message = message0;
      if (b->non_finite) {
        r.expect = "INVALID_ARGUMENT";  // refused by the message conversion, naming the vertex
        r.message = "has a NaN/Inf coordinate";
      } else if (static_cast<std::int64_t>(b->mesh.triangles.size()) >
                 node->max_request_triangles) {
        r.expect = "LIMIT_EXCEEDED";
        r.message = "max_request_triangles " + std::to_string(node->max_request_triangles);
      }
      const std::string name = node->name;
      const std::string u = units.empty() ? "mm" : units;  // the node's file default
      r.run = [name, b, u, precision] {
        pom::Reconstruct s;
        s.request.organ = kOrgan;
        s.request.mesh = b->mesh;
        s.request.units = u;
        s.request.precision = precision;
        s.request.volume_change_intended = true;
        return answerOf(call(name, "reconstruct", s).response);
      };
      routes.push_back(r);
    }
  }

  if (shape_entry) {
    Route r;
    r.name = "message";
    r.node = node;
    r.expect = expect0;
    r.message = message0;
    const std::string name = node->name;
    const auto mesh = std::make_shared<shape_msgs::Mesh>(polygonised(inputText(e)));
    r.run = [name, mesh, precision] {
      pom::Reconstruct s;
      s.request.organ = kOrgan;
      s.request.mesh = *mesh;
      s.request.units = "m";
      s.request.precision = precision;
      s.request.volume_change_intended = true;
      return answerOf(call(name, "reconstruct", s).response);
    };
    routes.push_back(r);
  }

  if (e.entry == "layers") {
    std::error_code ec;
    const std::string path = corpusPath(e);
    if (e.input[0] == '/' || !fs::is_regular_file(path, ec)) {
      *why = "layers reach the node as text (layers_yaml); the node never opens a layer file";
      return {};
    }
    Route r;
    r.name = "layers_yaml";
    r.node = node;
    r.expect = expect0;
    r.message = message0;
    const std::string name = node->name;
    const std::string text = pc::readFile(path);
    r.run = [name, text] {
      pom::Reconstruct s;
      s.request.organ = kOrgan;
      s.request.layers_yaml = text;
      return answerOf(call(name, "reconstruct", s).response);
    };
    routes.push_back(r);
  }
  return routes;
}

/// Runs one call and checks its outcome, and the model afterwards: unchanged on refusal; on
/// success the new model becomes the baseline.
void runAndCheck(const std::string& what, NodeUnderTest& n, const std::function<Answer()>& run,
                 const std::string& expect, const std::string& message, bool pending = false,
                 const std::string& pending_why = "") {
  const Answer a = run();
  ::testing::Test::RecordProperty(what, a.code + ": " + a.message);
  const bool ok =
      a.code == expect && (message == "-" || a.message.find(message) != std::string::npos);
  if (pending && !ok) {
    std::cout << "[ PENDING  ] " << what << ": " << pending_why << "; now " << a.code << ": "
              << a.message << "\n";
  } else {
    EXPECT_EQ(expect, a.code) << what << ": " << a.message;
    if (message != "-") {
      EXPECT_NE(std::string::npos, a.message.find(message))
          << what << ": the message does not name the defect ('" << message << "'):\n  "
          << a.message;
    }
  }
  if (a.code == "OK") {
    takeBaseline(n);  // the node accepted it: its new model is the reference from now on
  } else {
    expectUnchanged(n, what);
  }
  expectNothingNonFinite(what);
}

// ---------------------------------------------------------------------------------------------
// The manifest, through the node

class NodeCorpus : public ::testing::TestWithParam<pc::Entry> {};

TEST_P(NodeCorpus, ExactOutcomeAndModelUnchanged) {
  const pc::Entry& e = GetParam();
  std::string why;
  const std::vector<Route> routes = routesFor(e, &why);
  if (routes.empty()) {
    ::testing::Test::RecordProperty("not_node_reachable", why);
    if (!::testing::Test::HasFailure()) GTEST_SKIP() << "not node-reachable: " << why;
    return;
  }
  for (const Route& r : routes) {
    const std::string what = e.id + " via " + r.name + " on " + r.node->name;
    if (std::getenv("POM_CORPUS_VERBOSE")) std::cout << "  " << what << "\n";
    runAndCheck(what, *r.node, r.run, r.expect, r.message, e.status.rfind("pending", 0) == 0,
                e.status);
  }
}

std::string entryName(const ::testing::TestParamInfo<pc::Entry>& info) {
  std::string s = info.param.id;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(Manifest, NodeCorpus, ::testing::ValuesIn(pc::manifest()), entryName);

// ---------------------------------------------------------------------------------------------
// Node-only cases: path security, unknown names, NaN in every numeric request field, values out
// of range

struct NodeCase {
  std::string id, expect, message;
  std::function<Answer(const std::string& node)> run;
};

void PrintTo(const NodeCase& c, std::ostream* os) { *os << c.id; }

Answer reconstructUri(const std::string& node, const std::string& uri,
                      const std::string& roi = "") {
  pom::Reconstruct s;
  s.request.organ = kOrgan;
  s.request.mesh_uri = uri;
  s.request.roi = roi;
  return answerOf(call(node, "reconstruct", s).response);
}
Answer reconstructMesh(const std::string& node, const shape_msgs::Mesh& mesh,
                       const std::string& units = "m", double precision = 0.0) {
  pom::Reconstruct s;
  s.request.organ = kOrgan;
  s.request.mesh = mesh;
  s.request.units = units;
  s.request.precision = precision;
  return answerOf(call(node, "reconstruct", s).response);
}
Answer reconstructPrecision(const std::string& node, double precision) {
  pom::Reconstruct s;
  s.request.organ = kOrgan;
  s.request.precision = precision;
  return answerOf(call(node, "reconstruct", s).response);
}
template <typename S>
Answer particles(const std::string& node, const std::string& service, const std::string& organ,
                 double x, double y, double z, double radius, int count) {
  S s;
  s.request.organ = organ;
  s.request.where.x = x;
  s.request.where.y = y;
  s.request.where.z = z;
  s.request.region_radius = radius;
  s.request.count = count;
  return answerOf(call(node, service, s).response);
}
Answer loadModel(const std::string& node, const std::string& path) {
  pom::LoadModel s;
  s.request.path = path;
  return answerOf(call(node, "load_model", s).response);
}
Answer saveModel(const std::string& node, const std::string& path) {
  pom::SaveModel s;
  s.request.path = path;
  return answerOf(call(node, "save_model", s).response);
}

std::vector<NodeCase> nodeCases() {
  std::vector<NodeCase> c;
  auto work = [] { return g_suite->work_dir; };
  // --- path security (~reconstruct mesh_uri, ~load_model, ~save_model)
  c.push_back({"uri_outside", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) { return reconstructUri(n, "/etc/passwd"); }});
  c.push_back({"uri_file_scheme_outside", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) { return reconstructUri(n, "file:///etc/passwd"); }});
  c.push_back({"uri_dotdot_escape", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) {
                 return reconstructUri(n, pc::kCorpusDir + "/mesh/../../../CMakeLists.txt");
               }});
  c.push_back({"uri_dotdot_escape_workdir", "ACCESS_DENIED", "outside the allowed directories",
               [work](const std::string& n) {
                 return reconstructUri(n, work() + "/../../../../../../etc/passwd");
               }});
  c.push_back(
      {"uri_symlink_out", "ACCESS_DENIED", "outside the allowed directories",
       [work](const std::string& n) { return reconstructUri(n, work() + "/link_out.stl"); }});
  c.push_back(
      {"uri_symlinked_dir_out", "ACCESS_DENIED", "outside the allowed directories",
       [work](const std::string& n) { return reconstructUri(n, work() + "/etc_link/passwd"); }});
  c.push_back({"uri_relative", "ACCESS_DENIED", "only package:// URIs and absolute paths",
               [](const std::string& n) { return reconstructUri(n, "mesh/valid_box_mm.stl"); }});
  c.push_back({"uri_package_escape", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) {
                 return reconstructUri(n, "package://particle_organ_model/../../../../etc/passwd");
               }});
  c.push_back({"uri_unknown_package", "FILE_NOT_FOUND", "unknown package 'no_such_package_pom'",
               [](const std::string& n) {
                 return reconstructUri(n, "package://no_such_package_pom/liver.stl");
               }});
  c.push_back({"uri_missing", "FILE_NOT_FOUND", "does not exist", [work](const std::string& n) {
                 return reconstructUri(n, work() + "/missing.stl");
               }});
  c.push_back({"uri_nul_character", "ACCESS_DENIED", "NUL character", [work](const std::string& n) {
                 return reconstructUri(n, work() + "/a" + '\0' + "/../../etc/passwd");
               }});
  c.push_back({"uri_empty_load", "INVALID_ARGUMENT", "empty file URI",
               [](const std::string& n) { return loadModel(n, ""); }});
  c.push_back({"load_outside", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) { return loadModel(n, "/etc/passwd"); }});
  c.push_back({"load_symlink_out", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) { return loadModel(n, modelDir() + "/link_out.pom"); }});
  c.push_back({"load_mesh_dir_not_model_dir", "ACCESS_DENIED", "outside the allowed directories",
               [](const std::string& n) {
                 return loadModel(n, pc::kCorpusDir + "/mesh/valid_box_mm.stl");
               }});
  c.push_back(
      {"save_outside", "ACCESS_DENIED", "outside the allowed directories",
       [](const std::string& n) { return saveModel(n, "/tmp/pom_node_corpus_escape.pom"); }});
  c.push_back({"save_through_symlink", "ACCESS_DENIED", "not a regular file",
               [](const std::string& n) { return saveModel(n, modelDir() + "/victim_link.pom"); }});
  c.push_back({"save_package_uri", "ACCESS_DENIED", "read-only", [](const std::string& n) {
                 return saveModel(n, "package://particle_organ_model/x.pom");
               }});
  c.push_back({"mesh_and_uri", "INVALID_ARGUMENT", "not both", [](const std::string& n) {
                 pom::Reconstruct s;
                 s.request.organ = kOrgan;
                 s.request.mesh = blobSphere();
                 s.request.mesh_uri = pc::kCorpusDir + "/mesh/valid_box_mm.stl";
                 return answerOf(call(n, "reconstruct", s).response);
               }});
  c.push_back(
      {"rtstruct_without_roi", "INVALID_ARGUMENT", "give the ROI name", [](const std::string& n) {
         return reconstructUri(n, genDir() + "/rtstruct_two_rois.dcm");
       }});
  // --- unknown names
  c.push_back({"unknown_organ_reconstruct", "NOT_FOUND", "unknown organ 'spleen'",
               [](const std::string& n) {
                 pom::Reconstruct s;
                 s.request.organ = "spleen";
                 s.request.mesh = blobSphere();
                 return answerOf(call(n, "reconstruct", s).response);
               }});
  c.push_back({"unknown_organ_add", "NOT_FOUND", "spleen", [](const std::string& n) {
                 return particles<pom::AddParticles>(n, "add_particles", "spleen", 0, 0, 0.25, 0.01,
                                                     1);
               }});
  c.push_back({"unknown_organ_remove", "NOT_FOUND", "spleen", [](const std::string& n) {
                 return particles<pom::RemoveParticles>(n, "remove_particles", "spleen", 0, 0, 0.25,
                                                        0.01, 1);
               }});
  c.push_back({"unknown_organ_info", "NOT_FOUND", "spleen", [](const std::string& n) {
                 pom::GetModelInfo s;
                 s.request.organ = "spleen";
                 return answerOf(call(n, "get_model_info", s).response);
               }});
  c.push_back({"unknown_obstacle_motion", "NOT_FOUND", "diaphragm", [](const std::string& n) {
                 pom::SetObstacleMotion s;
                 s.request.obstacle = "diaphragm";
                 s.request.motion_yaml = "{type: static}";
                 return answerOf(call(n, "set_obstacle_motion", s).response);
               }});
  // --- NaN / Inf in every numeric request field
  for (double bad : {kNaN, kInf, -kInf}) {
    const std::string b = std::isnan(bad) ? "nan" : bad > 0 ? "inf" : "minus_inf";
    c.push_back({"reconstruct_precision_" + b, "INVALID_ARGUMENT", "precision",
                 [bad](const std::string& n) { return reconstructPrecision(n, bad); }});
    for (int k = 0; k < 3; ++k) {
      const std::string axis(1, "xyz"[k]);
      c.push_back({"reconstruct_mesh_vertex_" + axis + "_" + b, "INVALID_ARGUMENT",
                   "mesh.vertices[5] has a NaN/Inf coordinate", [bad, k](const std::string& n) {
                     auto m = blobSphere();
                     (k == 0 ? m.vertices[5].x : k == 1 ? m.vertices[5].y : m.vertices[5].z) = bad;
                     return reconstructMesh(n, m);
                   }});
      for (const std::string svc : {"add_particles", "remove_particles"}) {
        c.push_back({svc + "_where_" + axis + "_" + b, "INVALID_ARGUMENT", "where",
                     [bad, k, svc](const std::string& n) {
                       double w[3] = {0.0, 0.0, 0.25};
                       w[k] = bad;
                       return svc == "add_particles"
                                  ? particles<pom::AddParticles>(n, svc, kOrgan, w[0], w[1], w[2],
                                                                 0.01, 1)
                                  : particles<pom::RemoveParticles>(n, svc, kOrgan, w[0], w[1],
                                                                    w[2], 0.01, 1);
                     }});
      }
    }
    for (const std::string svc : {"add_particles", "remove_particles"}) {
      c.push_back({svc + "_region_radius_" + b, "INVALID_ARGUMENT", "region_radius",
                   [bad, svc](const std::string& n) {
                     return svc == "add_particles"
                                ? particles<pom::AddParticles>(n, svc, kOrgan, 0, 0, 0.25, bad, 1)
                                : particles<pom::RemoveParticles>(n, svc, kOrgan, 0, 0, 0.25, bad,
                                                                  1);
                   }});
    }
  }
  // NaN in the numbers of the YAML fields.
  c.push_back({"respiration_yaml_nan_period", "CONFIG_ERROR", "period", [](const std::string& n) {
                 pom::SetRespiration s;
                 s.request.driver_yaml = "{model: sinusoid, period: .nan}";
                 return answerOf(call(n, "set_respiration", s).response);
               }});
  c.push_back({"motion_yaml_nan_travel", "CONFIG_ERROR", "travel", [](const std::string& n) {
                 pom::SetObstacleMotion s;
                 s.request.obstacle = "plate";
                 s.request.motion_yaml = "{type: respiration, direction: [0, 0, 1], travel: .nan}";
                 return answerOf(call(n, "set_obstacle_motion", s).response);
               }});
  c.push_back({"motion_yaml_inf_direction", "CONFIG_ERROR", "direction", [](const std::string& n) {
                 pom::SetObstacleMotion s;
                 s.request.obstacle = "plate";
                 s.request.motion_yaml =
                     "{type: respiration, direction: [0, .inf, 1], travel: 0.01}";
                 return answerOf(call(n, "set_obstacle_motion", s).response);
               }});
  c.push_back({"layers_yaml_nan_radius", "CONFIG_ERROR", "radius", [](const std::string& n) {
                 pom::Reconstruct s;
                 s.request.organ = kOrgan;
                 s.request.layers_yaml = "{layers: [{name: skin, radius: .nan, band_min: 0.003}]}";
                 return answerOf(call(n, "reconstruct", s).response);
               }});
  // --- values out of range
  c.push_back({"precision_negative", "INVALID_ARGUMENT", "precision must be finite and >= 0",
               [](const std::string& n) { return reconstructPrecision(n, -0.001); }});
  c.push_back({"precision_larger_than_the_organ", "INVALID_ARGUMENT", "is larger than the organ",
               [](const std::string& n) { return reconstructPrecision(n, 0.05); }});
  c.push_back({"mesh_units_unknown", "INVALID_ARGUMENT", "unknown units 'inch'",
               [](const std::string& n) { return reconstructMesh(n, blobSphere(), "inch"); }});
  c.push_back({"mesh_triangle_index_out_of_range", "INVALID_ARGUMENT", "refers to vertex",
               [](const std::string& n) {
                 auto m = blobSphere();
                 m.triangles[3].vertex_indices[2] = 100000;
                 return reconstructMesh(n, m);
               }});
  c.push_back({"mesh_flat", "MESH_DEFECT", "volume", [](const std::string& n) {
                 auto m = blobSphere();
                 for (auto& v : m.vertices) v.z = 0.25;
                 return reconstructMesh(n, m);
               }});
  c.push_back({"mesh_sphere_in_mm_as_m", "INVALID_ARGUMENT", "a file in mm read as m?",
               [](const std::string& n) {
                 auto m = blobSphere();
                 for (auto& v : m.vertices) {
                   v.x *= 1000.0;
                   v.y *= 1000.0;
                   v.z *= 1000.0;
                 }
                 return reconstructMesh(n, m, "m");
               }});
  for (const std::string svc : {"add_particles", "remove_particles"}) {
    c.push_back(
        {svc + "_count_zero", "INVALID_ARGUMENT", "count must be > 0", [svc](const std::string& n) {
           return svc == "add_particles"
                      ? particles<pom::AddParticles>(n, svc, kOrgan, 0, 0, 0.25, 0.01, 0)
                      : particles<pom::RemoveParticles>(n, svc, kOrgan, 0, 0, 0.25, 0.01, 0);
         }});
    c.push_back({svc + "_count_negative", "INVALID_ARGUMENT", "count must be > 0",
                 [svc](const std::string& n) {
                   return svc == "add_particles"
                              ? particles<pom::AddParticles>(n, svc, kOrgan, 0, 0, 0.25, 0.01, -5)
                              : particles<pom::RemoveParticles>(n, svc, kOrgan, 0, 0, 0.25, 0.01,
                                                                -5);
                 }});
    c.push_back({svc + "_region_radius_negative", "INVALID_ARGUMENT", "region_radius",
                 [svc](const std::string& n) {
                   return svc == "add_particles"
                              ? particles<pom::AddParticles>(n, svc, kOrgan, 0, 0, 0.25, -0.01, 1)
                              : particles<pom::RemoveParticles>(n, svc, kOrgan, 0, 0, 0.25, -0.01,
                                                                1);
                 }});
  }
  c.push_back({"add_particles_above_max_particles", "LIMIT_EXCEEDED", "max_particles",
               [](const std::string& n) {
                 return particles<pom::AddParticles>(n, "add_particles", kOrgan, 0, 0, 0.25, 0.01,
                                                     2000000000);
               }});
  c.push_back({"respiration_driver_out_of_range", "CONFIG_ERROR", "n", [](const std::string& n) {
                 pom::SetRespiration s;
                 s.request.driver_yaml = "{model: lujan, period: 4.0, n: 9}";
                 return answerOf(call(n, "set_respiration", s).response);
               }});
  return c;
}

class NodeOnly : public ::testing::TestWithParam<NodeCase> {};

TEST_P(NodeOnly, ExactOutcomeAndModelUnchanged) {
  const NodeCase& c = GetParam();
  NodeUnderTest& n = mainNode();
  runAndCheck(
      c.id + " on " + n.name, n, [&] { return c.run(n.name); }, c.expect, c.message);
}

std::string caseName(const ::testing::TestParamInfo<NodeCase>& info) { return info.param.id; }

INSTANTIATE_TEST_SUITE_P(Node, NodeOnly, ::testing::ValuesIn(nodeCases()), caseName);

// ---------------------------------------------------------------------------------------------
// The subscribed topics: a bad message is refused (logged), nothing changes, the node goes on.
// Each bad message is followed on the same topic by a good one whose effect is visible: roscpp
// delivers a connection's messages in order and runs one subscription's callbacks one at a time,
// so when the good one's effect is seen, the bad ones have been handled.

TEST(NodeTopics, BoundaryMeshWithNaNOrUnknownOrganIsRefused) {
  NodeUnderTest& n = mainNode();
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<pom::NamedMesh>(n.name + "/boundary_mesh", 16);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(20.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline)
    ros::WallDuration(0.01).sleep();
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  const std::size_t reports_before = n.reports->received();
  auto send = [&](const std::string& organ, const shape_msgs::Mesh& m, const std::string& frame) {
    pom::NamedMesh msg;
    msg.header.stamp = ros::Time::now();
    msg.header.frame_id = frame;
    msg.name = organ;
    msg.mesh = m;
    msg.units = "m";
    pub.publish(msg);
  };
  for (int k = 0; k < 3; ++k) {
    for (double bad : {kNaN, kInf}) {
      auto m = blobSphere();
      (k == 0 ? m.vertices[9].x : k == 1 ? m.vertices[9].y : m.vertices[9].z) = bad;
      send(kOrgan, m, "");
    }
  }
  send("spleen", blobSphere(), "");
  send(kOrgan, blobSphere(), "some_other_frame");
  auto empty = blobSphere();
  empty.vertices.clear();
  empty.triangles.clear();
  send(kOrgan, empty, "");
  // The good one: a sphere of 1.8 cm (its report names its 320 triangles; nothing else may come).
  send(kOrgan, icosphere(0.018, Eigen::Vector3d(0, 0, 0.25)), "patient");
  const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(60.0);
  while (n.reports->received() == reports_before && ros::WallTime::now() < until)
    ros::WallDuration(0.01).sleep();
  const auto after = n.reports->since(reports_before);
  ASSERT_EQ(1u, after.size()) << "expected exactly the good mesh's report";
  EXPECT_EQ(kOrgan, after[0]->organ);
  EXPECT_NE(std::string::npos, after[0]->boundary.find("320")) << after[0]->boundary;
  takeBaseline(n);
  expectNothingNonFinite("~boundary_mesh");
}

/// Centroid of the plate's obstacle marker (its posed display mesh).
bool plateCentre(const visualization_msgs::MarkerArray& a, Eigen::Vector3d* c) {
  for (const auto& m : a.markers) {
    if (m.ns != "obstacles" || m.type != visualization_msgs::Marker::TRIANGLE_LIST) continue;
    if (m.points.empty()) continue;
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (const auto& p : m.points) s += Eigen::Vector3d(p.x, p.y, p.z);
    *c = s / static_cast<double>(m.points.size());
    return true;
  }
  return false;
}

TEST(NodeTopics, ObstaclePosesWithNaNOrUnknownNameAreRefused) {
  NodeUnderTest& n = mainNode();
  ros::NodeHandle nh;
  // Subscribed here only: a typed copy of every ~markers message of the whole run would double
  // what the test process receives and decodes (under ThreadSanitizer it fell behind the three
  // nodes, and service answers waited behind the markers on roscpp's one network thread).
  Latest<visualization_msgs::MarkerArray> markers(nh, n.name + "/markers");
  ros::Publisher pub = nh.advertise<pom::NamedPoseArray>(n.name + "/obstacle_poses", 64);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(20.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline)
    ros::WallDuration(0.01).sleep();
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  auto send = [&](const std::string& name, const std::array<double, 7>& v) {
    pom::NamedPoseArray a;
    a.header.stamp = ros::Time::now();
    pom::NamedPose p;
    p.name = name;
    p.pose.position.x = v[0];
    p.pose.position.y = v[1];
    p.pose.position.z = v[2];
    p.pose.orientation.x = v[3];
    p.pose.orientation.y = v[4];
    p.pose.orientation.z = v[5];
    p.pose.orientation.w = v[6];
    a.poses.push_back(p);
    pub.publish(a);
  };
  for (int field = 0; field < 7; ++field) {
    for (double bad : {kNaN, kInf}) {
      std::array<double, 7> v = {0, 0, -0.25, 0, 0, 0, 1};
      v[field] = bad;
      send("plate", v);
    }
  }
  send("diaphragm", {0, 0, -0.25, 0, 0, 0, 1});
  send("plate", {0, 0, -0.25, 0, 0, 0, 0});        // a zero quaternion
  send("plate", {0.01, 0.02, -0.31, 0, 0, 0, 1});  // the good one
  auto m = markers.waitFor(ros::Time::now(), 60.0, [](const visualization_msgs::MarkerArray& a) {
    Eigen::Vector3d c;
    return plateCentre(a, &c) && std::abs(c.z() + 0.31) < 1e-9;
  });
  ASSERT_TRUE(m) << "the plate never reached the good pose";
  Eigen::Vector3d c;
  plateCentre(*m, &c);
  EXPECT_NEAR(0.01, c.x(), 1e-9);
  EXPECT_NEAR(0.02, c.y(), 1e-9);
  expectUnchanged(n, "~obstacle_poses");
  expectNothingNonFinite("~obstacle_poses");
}

TEST(NodeTopics, RespirationSamplesWithNaNAreRefused) {
  NodeUnderTest& n = mainNode();
  ros::NodeHandle nh;
  Latest<pom::OrganStateArray> state(nh, n.name + "/state");
  ros::Publisher pub = nh.advertise<pom::RespirationSample>(n.name + "/respiration_signal", 64);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(20.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline)
    ros::WallDuration(0.01).sleep();
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  // Samples are applied by the simulation thread: it runs for this test.
  ASSERT_EQ(pom::StatusCode::OK, call<pom::Trigger>(n.name, "resume").response.code);
  std::set<ros::Time> bad_stamps;
  ros::Time stamp = ros::Time::now();
  auto send = [&](double amplitude, bool has_phase, double phase, bool bad) {
    pom::RespirationSample s;
    stamp += ros::Duration(0.001);
    s.header.stamp = stamp;
    s.amplitude = amplitude;
    s.has_phase = has_phase;
    s.phase = phase;
    pub.publish(s);
    if (bad) bad_stamps.insert(stamp);
  };
  send(kNaN, false, 0.0, true);
  send(kInf, false, 0.0, true);
  send(-kInf, false, 0.0, true);
  send(0.5, true, kNaN, true);
  send(0.5, true, kInf, true);
  send(0.5, true, 1.5, true);  // phase outside [0, 1)
  send(0.5, true, -0.1, true);
  send(1.0, false, 0.0, false);  // the good one: a jump from 0 to 1
  const ros::Time good = stamp;
  auto s = state.waitFor(ros::Time(0), 60.0, [&](const pom::OrganStateArray& m) {
    return m.respiration_stamp == good;
  });
  ASSERT_TRUE(s) << "the good sample was never reflected in ~state";
  EXPECT_DOUBLE_EQ(1.0, s->respiration_amplitude);
  const auto states = state.since(0);
  for (const auto& m : states) {
    EXPECT_FALSE(bad_stamps.count(m->respiration_stamp))
        << "a refused sample was reflected in ~state";
  }
  // The good sample is a jump from 0 to 1: the amplitude approached it at most at
  // ~max_respiration_rate (default 4 per simulated second) between any two states.
  double rate = 4.0;
  ros::param::get(n.name + "/max_respiration_rate", rate);
  for (std::size_t i = 1; i < states.size(); ++i) {
    const double da =
        std::abs(states[i]->respiration_amplitude - states[i - 1]->respiration_amplitude);
    const double dt = states[i]->sim_time - states[i - 1]->sim_time;
    EXPECT_LE(da, rate * std::max(dt, 0.0) + 1e-9)
        << "the amplitude jumped by " << da << " in " << dt << " s of simulated time";
  }
  std::size_t particles = 0;
  for (const auto& o : s->organs) particles += o.particles;
  EXPECT_EQ(n.cloud_points, particles);
  ASSERT_EQ(pom::StatusCode::OK, call<pom::Trigger>(n.name, "pause").response.code);
  takeBaseline(n);  // the model moved while running
  expectNothingNonFinite("~respiration_signal");
}

// ---------------------------------------------------------------------------------------------
// Last: every topic of every node was checked, and nothing was NaN.

// (A parameterized suite, registered after the others: gtest runs the plain TESTs first, then
// the parameterized suites in the order of their definition.)
class NodeZZ : public ::testing::TestWithParam<int> {};

TEST_P(NodeZZ, EveryPublishedMessageWasFinite) {
  const auto counts = g_suite->watch->counts();
  for (const auto& t : g_suite->watch->topics()) {
    if (t == "/rosout" || t == "/tf_static") continue;  // may publish nothing after start
    EXPECT_GT(counts.count(t) ? counts.at(t) : 0u, 0u) << t << ": nothing received";
  }
  std::size_t total = 0;
  for (const auto& [t, k] : counts) {
    total += k;
    std::cout << "  checked " << k << " messages on " << t << "\n";
  }
  EXPECT_GT(total, 100u);
  const auto bad = g_suite->watch->violations();
  for (const auto& b : bad) ADD_FAILURE() << b;
}

INSTANTIATE_TEST_SUITE_P(Last, NodeZZ, ::testing::Values(0));

}  // namespace

// ---------------------------------------------------------------------------------------------

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "node_corpus_test");
  ros::AsyncSpinner spinner(4);
  spinner.start();
  ros::NodeHandle nh, pnh("~");
  Suite suite;
  g_suite = &suite;
  std::vector<std::string> names;
  if (!pnh.getParam("work_dir", suite.work_dir) || !pnh.getParam("nodes", names) || names.empty()) {
    std::cerr << "node_corpus_test: needs the private parameters work_dir and nodes\n";
    return 2;
  }
  std::error_code ec;
  fs::create_directories(genDir(), ec);
  fs::create_directories(modelDir(), ec);
  pc::writeGeneratedInputs(genDir());
  fs::create_symlink("/etc/passwd", suite.work_dir + "/link_out.stl", ec);
  fs::create_directory_symlink("/etc", suite.work_dir + "/etc_link", ec);
  fs::create_symlink("/etc/passwd", modelDir() + "/link_out.pom", ec);
  pc::writeFile(modelDir() + "/victim.pom", "not to be overwritten");
  fs::create_symlink(modelDir() + "/victim.pom", modelDir() + "/victim_link.pom", ec);

  const particle_organ_model_ros::NodeOptions d;
  for (const auto& name : names) {
    NodeUnderTest n;
    n.name = "/" + name;
    int v = 0;
    n.max_request_triangles =
        nh.getParam(n.name + "/max_request_triangles", v) ? v : d.max_request_triangles;
    n.max_file_bytes = nh.getParam(n.name + "/max_file_bytes", v) ? v : d.max_file_bytes;
    n.max_particles = nh.getParam(n.name + "/max_particles", v) ? v : d.max_particles;
    nh.getParam(n.name + "/allowed_mesh_dirs", n.mesh_dirs);
    nh.getParam(n.name + "/allowed_model_dirs", n.model_dirs);
    n.cloud = std::make_unique<Latest<sensor_msgs::PointCloud2>>(nh, n.name + "/particles");
    n.reports =
        std::make_unique<Latest<pom::ReconstructionReport>>(nh, n.name + "/reconstruction_reports");
    suite.nodes.push_back(std::move(n));
  }
  // Every node up, paused, its model recorded; the world file magic from a saved model.
  for (auto& n : suite.nodes) {
    if (!ros::service::waitForService(n.name + "/pause", ros::Duration(60.0))) {
      std::cerr << "node_corpus_test: " << n.name << " did not start\n";
      return 2;
    }
    call<pom::Trigger>(n.name, "pause");
  }
  std::vector<std::string> full_names;
  for (const auto& n : suite.nodes) full_names.push_back(n.name);
  suite.watch = std::make_unique<node_probe::NonFiniteWatch>(nh, full_names);
  for (auto& n : suite.nodes) {
    // The latched report of the start's reconstruction first, so that the report counts of the
    // ~boundary_mesh test see only what that test causes.
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(30.0);
    while (n.reports->received() == 0 && ros::WallTime::now() < until)
      ros::WallDuration(0.01).sleep();
    takeBaseline(n);
    if (n.info.empty()) {
      std::cerr << "node_corpus_test: no model from " << n.name << "\n";
      return 2;
    }
  }
  {
    const auto saved = saveModel(mainNode().name, modelDir() + "/start.pom");
    if (saved.code != "OK") {
      std::cerr << "node_corpus_test: cannot save the start model: " << saved.message << "\n";
      return 2;
    }
    suite.world_magic = pc::readFile(modelDir() + "/start.pom").substr(0, 8);
  }
  const int r = RUN_ALL_TESTS();
  if (!std::getenv("POM_CORPUS_KEEP")) fs::remove_all(suite.work_dir, ec);
  g_suite = nullptr;
  ros::shutdown();
  return r;
}

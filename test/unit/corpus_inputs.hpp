/// @file corpus_inputs.hpp
/// The corpus of bad inputs (test/corpus/manifest.tsv) as data for the tests that run it: the
/// manifest reader and the generators of the inputs that are made at test time (binary STL,
/// corrupted models, RTSTRUCT files, deep nesting). Shared by test/unit/corpus_test.cpp (the core
/// and organ_tool) and test/ros/node_corpus_test.cpp (the node's services), so that a new entry is
/// tried through every entry point that can take it. Needs POM_SOURCE_DIR.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

#if __has_include("particle_organ_model/core/shapes/rtstruct.hpp")
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#define POM_CORPUS_HAVE_RTSTRUCT 1
#endif

namespace pom_corpus {

namespace core = ::particle_organ_model::core;

inline const std::string kCorpusDir = std::string(POM_SOURCE_DIR) + "/test/corpus";

// ---------------------------------------------------------------------------------------------
// The manifest

struct Entry {
  std::string id, entry, input, args, expect, message, status;
  int line = 0;
};

// gtest prints a parameter with this (instead of its bytes).
inline void PrintTo(const Entry& e, std::ostream* os) {
  *os << e.id << " (manifest line " << e.line << ")";
}

inline std::vector<std::string> splitTabs(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t tab = line.find('\t', start);
    out.push_back(line.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
    if (tab == std::string::npos) break;
    start = tab + 1;
  }
  return out;
}

inline std::vector<Entry> readManifest() {
  std::vector<Entry> entries;
  std::ifstream in(kCorpusDir + "/manifest.tsv");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    const auto f = splitTabs(line);
    Entry e;
    e.line = n;
    if (f.size() != 7) {
      e.id = "bad_manifest_line_" + std::to_string(n);
      e.entry = "<malformed manifest line>";
    } else {
      e.id = f[0];
      e.entry = f[1];
      e.input = f[2];
      e.args = f[3];
      e.expect = f[4];
      e.message = f[5];
      e.status = f[6];
    }
    entries.push_back(e);
  }
  return entries;
}

inline const std::vector<Entry>& manifest() {
  static const std::vector<Entry> entries = readManifest();
  return entries;
}

inline std::vector<std::string> splitSpaces(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string w;
  while (is >> w) out.push_back(w);
  return out;
}

/// "key=value key=value" -> map.
inline std::map<std::string, std::string> keyValues(const std::string& args) {
  std::map<std::string, std::string> kv;
  if (args == "-") return kv;
  for (const std::string& w : splitSpaces(args)) {
    const auto eq = w.find('=');
    kv[w.substr(0, eq)] = eq == std::string::npos ? "" : w.substr(eq + 1);
  }
  return kv;
}

// ---------------------------------------------------------------------------------------------
// Generated inputs (too big, binary, or derived from a valid file by one corruption)

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

inline void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <class T>
inline void put(std::string* s, const T& v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

/// A binary STL (own writer: independent of the mesh unit under test).
inline std::string binaryStl(const std::vector<std::array<core::Vec3, 3>>& tris,
                             std::uint32_t claimed = std::numeric_limits<std::uint32_t>::max()) {
  std::string s(80, ' ');
  s.replace(0, 20, "corpus binary stl   ");
  put(&s, claimed == std::numeric_limits<std::uint32_t>::max()
              ? static_cast<std::uint32_t>(tris.size())
              : claimed);
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put(&s, 0.0f);  // normal: ignored by readers
    for (const auto& p : t)
      for (int k = 0; k < 3; ++k) put(&s, static_cast<float>(p[k]));
    put(&s, static_cast<std::uint16_t>(0));
  }
  return s;
}

/// The 12 triangles of a closed, outward box of the given full sizes centred at the origin [mm].
inline std::vector<std::array<core::Vec3, 3>> boxTriangles(double sx, double sy, double sz) {
  auto v = [&](int x, int y, int z) {
    return core::Vec3((x ? 0.5 : -0.5) * sx, (y ? 0.5 : -0.5) * sy, (z ? 0.5 : -0.5) * sz);
  };
  const int quads[6][4][3] = {
      {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}}, {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}},
      {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}}, {{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}},
      {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}, {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}};
  std::vector<std::array<core::Vec3, 3>> tris;
  for (const auto& q : quads) {
    const core::Vec3 a = v(q[0][0], q[0][1], q[0][2]), b = v(q[1][0], q[1][1], q[1][2]),
                     c = v(q[2][0], q[2][1], q[2][2]), d = v(q[3][0], q[3][1], q[3][2]);
    tris.push_back({a, b, c});
    tris.push_back({a, c, d});
  }
  return tris;
}

/// boxTriangles() with every quad split into n x n quads (12 n^2 triangles, closed, outward).
inline std::vector<std::array<core::Vec3, 3>> finerBoxTriangles(double sx, double sy, double sz,
                                                                int n) {
  std::vector<std::array<core::Vec3, 3>> tris;
  for (const auto& t : boxTriangles(sx, sy, sz)) tris.push_back(t);
  std::vector<std::array<core::Vec3, 3>> fine;
  for (std::size_t q = 0; q + 1 < tris.size(); q += 2) {
    const core::Vec3 a = tris[q][0], b = tris[q][1], c = tris[q][2], d = tris[q + 1][2];
    auto at = [&](int i, int j) {  // bilinear over the quad a b c d
      const double u = static_cast<double>(i) / n, w = static_cast<double>(j) / n;
      return core::Vec3((1 - u) * (1 - w) * a + u * (1 - w) * b + u * w * c + (1 - u) * w * d);
    };
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        fine.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
        fine.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
      }
    }
  }
  return fine;
}

inline std::uint64_t fnv1a64(const char* data, std::size_t n) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

constexpr std::size_t kModelHeader = 24;

/// Recomputes the trailing payload hash of a native model (so that a corruption reaches the
/// validation behind the checksum).
inline void fixModelHash(std::string* bytes) {
  std::uint64_t length = 0;
  std::memcpy(&length, bytes->data() + 16, 8);
  const std::uint64_t h = fnv1a64(bytes->data() + kModelHeader, length);
  std::memcpy(&(*bytes)[kModelHeader + length], &h, 8);
}

/// Offset of the f64 that follows the first serialised string `key` in a model.
inline std::size_t offsetAfterKey(const std::string& bytes, const std::string& key) {
  std::string needle;
  put(&needle, static_cast<std::uint32_t>(key.size()));
  needle += key;
  const std::size_t at = bytes.find(needle, kModelHeader);
  if (at == std::string::npos) throw std::runtime_error("corpus: key '" + key + "' not in model");
  return at + needle.size();
}

inline core::OrganReconstruction smallModel() {
  core::OrganReconstruction m;
  m.source = "corpus";
  m.units = core::LengthUnit::kMetre;
  core::Layer skin;
  skin.name = "skin";
  skin.radius = 0.005;
  skin.band_min = 0.005;
  skin.lj_e = 1e-4;
  m.layers = {skin};
  m.options.precision = 0.005;
  m.particles.add(core::Vec3(0.0, 0.0, 0.0), 0.005, skin.particleMass(), 0, 0);
  m.particles.add(core::Vec3(0.01, 0.0, 0.0), 0.005, skin.particleMass(), 0, 0);
  m.surface.vertices = {core::Vec3(-0.03, -0.03, -0.03), core::Vec3(0.05, -0.03, -0.03),
                        core::Vec3(-0.03, 0.05, -0.03), core::Vec3(-0.03, -0.03, 0.05)};
  m.surface.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

using Generator = std::function<std::string()>;

inline const std::map<std::string, Generator>& generators() {
  static const std::map<std::string, Generator> g = {
      // YAML nested 100000 deep: a recursive parser must refuse it, not overflow its stack.
      {"deep_nesting.yaml",
       [] { return "organs: " + std::string(100000, '[') + std::string(100000, ']') + "\n"; }},
      {"deep_union.txt",
       [] {
         std::string s;
         for (int i = 0; i < 100000; ++i) s += "union(";
         s += "sphere:r=0.05";
         for (int i = 0; i < 100000; ++i) s += "|sphere:r=0.04)";
         return s;
       }},
      // --- binary STL
      {"binary_nan.stl",
       [] {
         auto t = boxTriangles(40, 30, 20);
         t[4][1].y() = std::numeric_limits<double>::quiet_NaN();
         return binaryStl(t);
       }},
      {"binary_empty.stl", [] { return binaryStl({}); }},
      {"zero_bytes.stl", [] { return std::string(); }},
      {"truncated_binary.stl",
       [] {
         const std::string full = binaryStl(boxTriangles(40, 30, 20));
         return full.substr(0, 84 + 5 * 50 + 17);
       }},
      // 3 of the 4 faces of a tetrahedron (the liver request of issue 18): half its edges open.
      {"open_tetrahedron.stl",
       [] {
         const core::Vec3 a(0, 0, 0), b(60, 0, 0), c(0, 60, 0), d(0, 0, 60);
         return binaryStl({{a, c, b}, {a, b, d}, {a, d, c}});
       }},
      // A sphere of 50 mm (5120 triangles) with its upper half cut away: 96 of 3840 edges open
      // (2.5 %), but the winding-number volume is 34 % above the closed-hull volume.
      {"open_bowl.stl",
       [] {
         const core::TriangleMesh m = core::makeIcosphere(50.0, 4);
         std::vector<std::array<core::Vec3, 3>> tris;
         for (const core::Triangle& t : m.triangles) {
           const std::array<core::Vec3, 3> tri = {m.vertices[t[0]], m.vertices[t[1]],
                                                  m.vertices[t[2]]};
           if (tri[0].z() + tri[1].z() + tri[2].z() < 0.0) tris.push_back(tri);
         }
         return binaryStl(tris);
       }},
      // A closed 768-triangle box with one triangle missing: 3 of 1152 edges open, usable.
      {"box_one_hole.stl",
       [] {
         auto t = finerBoxTriangles(40, 30, 20, 8);
         t.erase(t.begin() + 100);
         return binaryStl(t);
       }},
      {"claims_4e9_triangles.stl", [] { return binaryStl(boxTriangles(40, 30, 20), 4000000000u); }},
      {"many_triangles.stl",
       [] {
         // 2400 triangles: a 20 x 20 grid of little boxes (closed, disjoint).
         std::vector<std::array<core::Vec3, 3>> tris;
         for (int i = 0; i < 20; ++i) {
           for (int j = 0; j < 10; ++j) {
             for (auto t : boxTriangles(4, 4, 4)) {
               for (auto& p : t) p += core::Vec3(10.0 * i, 10.0 * j, 0.0);
               tris.push_back(t);
             }
           }
         }
         return binaryStl(tris);
       }},
      // --- native models: one valid, then one corruption each
      {"model_valid.pom", [] { return core::encodeModel(smallModel()); }},
      {"model_truncated_header.pom", [] { return core::encodeModel(smallModel()).substr(0, 10); }},
      {"model_truncated_payload.pom",
       [] {
         const std::string b = core::encodeModel(smallModel());
         return b.substr(0, b.size() / 2);
       }},
      {"model_bit_flip.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         b[b.size() / 2] = static_cast<char>(b[b.size() / 2] ^ 0x10);
         return b;
       }},
      {"model_future_version.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         const std::uint32_t v = 99;
         std::memcpy(&b[8], &v, 4);
         return b;
       }},
      {"model_trailing_bytes.pom", [] { return core::encodeModel(smallModel()) + "extra"; }},
      {"model_nan_position.pom",
       [] {
         auto m = smallModel();
         m.particles.position[1].z() = std::numeric_limits<double>::quiet_NaN();
         return core::encodeModel(m);
       }},
      {"model_bad_layer.pom",
       [] {
         auto m = smallModel();
         m.particles.layer[1] = 7;
         return core::encodeModel(m);
       }},
      {"model_negative_mass.pom",
       [] {
         auto m = smallModel();
         m.particles.mass[0] = -1.0;
         return core::encodeModel(m);
       }},
      {"model_bad_triangle.pom",
       [] {
         auto m = smallModel();
         m.surface.triangles[2][1] = 40;
         return core::encodeModel(m);
       }},
      {"model_huge_count.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         const std::size_t at = offsetAfterKey(b, "edge_radius_ratio") + 8;
         const std::uint64_t n = 1ull << 60;
         std::memcpy(&b[at], &n, 8);
         fixModelHash(&b);
         return b;
       }},
      {"model_option_overflow.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         const double v = 1e300;  // into an int field
         std::memcpy(&b[offsetAfterKey(b, "threads")], &v, 8);
         fixModelHash(&b);
         return b;
       }},
      {"model_option_negative_count.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         const double v = -1.0;  // into a std::size_t field
         std::memcpy(&b[offsetAfterKey(b, "max_particles")], &v, 8);
         fixModelHash(&b);
         return b;
       }},
      {"model_option_not_bool.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         const double v = 2.0;  // into a bool field
         std::memcpy(&b[offsetAfterKey(b, "snap_skin")], &v, 8);
         fixModelHash(&b);
         return b;
       }},
      {"model_option_nan.pom",
       [] {
         std::string b = core::encodeModel(smallModel());
         const double v = std::numeric_limits<double>::quiet_NaN();
         std::memcpy(&b[offsetAfterKey(b, "precision")], &v, 8);
         fixModelHash(&b);
         return b;
       }},
      // --- scenes with a tracked point from an RTSTRUCT point ROI (rtstruct_point_roi.dcm,
      //     generated next to them; the fiducial is at (10.5, -2, 6) mm)
      {"scene_rtstruct_point.yaml",
       [] {
         return "name: corpus\nduration: 0.002\ntracked_points: [{rtstruct: "
                "rtstruct_point_roi.dcm, "
                "roi: Fiducial}]\norgans:\n  - {name: ball, shape: \"sphere:r=0.02,center=0.01;0;"
                "0.006\", precision: 0.005}\n";
       }},
      {"scene_rtstruct_point_outside.yaml",
       [] {
         return "name: corpus\nduration: 0.002\ntracked_points: [{rtstruct: "
                "rtstruct_point_roi.dcm, "
                "roi: Fiducial}]\norgans:\n  - {name: ball, shape: \"sphere:r=0.02,center=0.1;0;"
                "0.006\", precision: 0.005}\n";
       }},
      {"scene_rtstruct_point_no_marker.yaml",
       [] {
         return "name: corpus\nduration: 0.002\norgans:\n  - name: ball\n    shape: "
                "\"sphere:r=0.02\"\n    precision: 0.005\n    tracked_points: [{rtstruct: "
                "rtstruct_point_roi.dcm, roi: organ}]\n";
       }},
      // --- a scene that loads a corrupted model (written next to it)
      {"scene_with_corrupt_model.yaml",
       [] {
         return "name: corpus\nduration: 0.001\norgans:\n  - {name: liver, model: "
                "model_bit_flip.pom}\n";
       }},
  };
  return g;
}

#ifdef POM_CORPUS_HAVE_RTSTRUCT
/// A square contour of side `side` [m] in the plane z, optionally as a bow tie (self-crossing).
inline std::vector<core::Vec3> squareContour(double side, double z, bool bow_tie = false) {
  const double h = side / 2;
  if (bow_tie) return {{-h, -h, z}, {h, h, z}, {h, -h, z}, {-h, 0.3 * h, z}};  // AB crosses CD
  return {{-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}};
}

/// A circle of n points (counter-clockwise, or clockwise for a hole) in the plane z [m].
inline std::vector<core::Vec3> circleContour(double cx, double cy, double r, double z, int n,
                                             bool ccw = true) {
  std::vector<core::Vec3> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n * (ccw ? 1 : -1);
    p.emplace_back(cx + r * std::cos(a), cy + r * std::sin(a), z);
  }
  return p;
}

/// A keyhole contour as planning systems write a region with holes: the outer boundary, and
/// after outer point `at[h]` a zero-width cut to hole h's first point, the hole back to that
/// point, and the cut back to the outer boundary.
inline std::vector<core::Vec3> keyholeContour(const std::vector<core::Vec3>& outer,
                                              const std::vector<int>& at,
                                              const std::vector<std::vector<core::Vec3>>& holes) {
  std::vector<core::Vec3> out;
  for (int i = 0; i < static_cast<int>(outer.size()); ++i) {
    out.push_back(outer[i]);
    for (std::size_t h = 0; h < holes.size(); ++h) {
      if (at[h] != i) continue;
      out.insert(out.end(), holes[h].begin(), holes[h].end());
      out.push_back(holes[h].front());
      out.push_back(outer[i]);
    }
  }
  return out;
}

inline core::RtStructRoi namedRoi(int number, const std::string& name) {
  core::RtStructRoi roi;
  roi.number = number;
  roi.name = name;
  return roi;
}

inline void writeRois(const std::string& path, std::vector<core::RtStructRoi> rois) {
  core::RtStructureSet set;
  set.rois = std::move(rois);
  core::writeRtStruct(path, set);
}

/// RTSTRUCT files, written with shapes' writer (which the reader must read back).
inline const std::map<std::string, std::function<void(const std::string&)>>& fileGenerators() {
  static const std::map<std::string, std::function<void(const std::string&)>> g = {
      {"rtstruct_two_rois.dcm",
       [](const std::string& path) {
         core::RtStructureSet set;
         core::RtStructRoi liver, kidney;
         liver.number = 1;
         liver.name = "liver";
         kidney.number = 2;
         kidney.name = "kidney";
         for (int k = 0; k < 5; ++k) {
           liver.contours.push_back(squareContour(0.12, 0.005 * k));
           kidney.contours.push_back(squareContour(0.05, 0.003 * k));
         }
         set.rois = {liver, kidney};
         core::writeRtStruct(path, set);
       }},
      {"rtstruct_self_intersecting.dcm",
       [](const std::string& path) {
         core::RtStructureSet set;
         core::RtStructRoi liver;
         liver.number = 1;
         liver.name = "liver";
         for (int k = 0; k < 5; ++k)
           liver.contours.push_back(squareContour(0.12, 0.005 * k, k == 2));
         set.rois = {liver};
         core::writeRtStruct(path, set);
       }},
      // --- RTSTRUCTs as planning systems write them
      {"rtstruct_keyhole_ring.dcm",  // a ring as one keyhole contour per slice (5 slices)
       [](const std::string& path) {
         auto ring = namedRoi(1, "ring");
         for (int k = 0; k < 5; ++k) {
           const double z = 0.004 * k;
           // The cut radial at 30k degrees (outer point 6k, hole point (48 - 4k) % 48).
           auto hole = circleContour(0, 0, 0.015, z, 48, false);
           std::rotate(hole.begin(), hole.begin() + (48 - 4 * k) % 48, hole.end());
           ring.contours.push_back(
               keyholeContour(circleContour(0, 0, 0.03, z, 72), {6 * k}, {hole}));
         }
         writeRois(path, {ring});
       }},
      {"rtstruct_keyhole_two_holes.dcm",  // one keyhole contour with two holes per slice
       [](const std::string& path) {
         auto lung = namedRoi(1, "lung");
         for (int k = 0; k < 8; ++k) {
           const double z = 0.003 * k;
           auto left = circleContour(-0.02, 0, 0.008, z, 40, false);
           std::rotate(left.begin(), left.begin() + 20, left.end());  // start at its right side
           lung.contours.push_back(
               keyholeContour(circleContour(0, 0, 0.04, z, 96), {0, 48},
                              {circleContour(0.02, 0, 0.008, z, 40, false), left}));
         }
         writeRois(path, {lung});
       }},
      {"rtstruct_touching.dcm",  // lobes touching at a corner; halves sharing a side
       [](const std::string& path) {
         auto lobes = namedRoi(1, "lobes"), halves = namedRoi(2, "halves");
         auto square = [](double x0, double y0, double z) {
           const double s = 0.02;
           return std::vector<core::Vec3>{
               {x0, y0, z}, {x0 + s, y0, z}, {x0 + s, y0 + s, z}, {x0, y0 + s, z}};
         };
         for (int k = 0; k < 8; ++k) {
           const double z = 0.003 * k;
           lobes.contours.push_back(square(0, 0, z));
           lobes.contours.push_back(square(0.02, 0.02, z));
           halves.contours.push_back(square(0, 0, z));
           halves.contours.push_back(square(0.02, 0, z));
         }
         writeRois(path, {lobes, halves});
       }},
      {"rtstruct_figure_eight.dcm",  // slice 1 crosses itself at (0.1, 0.2, 0.003) m
       [](const std::string& path) {
         auto roi = namedRoi(1, "liver");
         for (int k = 0; k < 4; ++k) {
           std::vector<core::Vec3> p;
           for (int i = 0; i < 63; ++i) {
             const double t = 2 * M_PI * (i + 0.25) / 63;  // lemniscate of Gerono
             p.emplace_back(0.1 + 0.03 * std::sin(t), 0.2 + 0.03 * std::sin(t) * std::cos(t),
                            0.003 * k);
           }
           roi.contours.push_back(k == 1 ? p : circleContour(0.1, 0.2, 0.02, 0.003 * k, 48));
         }
         writeRois(path, {roi});
       }},
      {"rtstruct_point_roi.dcm",  // a fiducial (POINT) beside an organ
       [](const std::string& path) {
         auto organ = namedRoi(1, "organ"), fiducial = namedRoi(2, "Fiducial");
         for (int k = 0; k < 4; ++k)
           organ.contours.push_back(circleContour(0, 0, 0.03, 0.004 * k, 48));
         fiducial.interpreted_type = "MARKER";
         fiducial.markers = {core::Vec3(0.0105, -0.002, 0.006)};
         writeRois(path, {organ, fiducial});
       }},
      {"rtstruct_open_planar.dcm",  // open contours: alone, and beside closed ones
       [](const std::string& path) {
         auto line = namedRoi(1, "line"), body = namedRoi(2, "body");
         for (int k = 0; k < 4; ++k) {
           const double z = 0.004 * k;
           line.open_contours.push_back({{0, 0, z}, {0.01, 0.005, z}, {0.02, 0, z}});
           body.contours.push_back(circleContour(0, 0, 0.03, z, 48));
         }
         body.open_contours.push_back({{-0.01, 0, 0.004}, {0.01, 0, 0.004}});
         writeRois(path, {line, body});
       }},
      {"rtstruct_few_points.dcm",  // slice 2: three points, two of them equal to 0.001 mm
       [](const std::string& path) {
         auto roi = namedRoi(1, "organ");
         for (int k = 0; k < 4; ++k) {
           const double z = 0.004 * k;
           roi.contours.push_back(
               k == 2 ? std::vector<core::Vec3>{{0, 0, z}, {1e-7, 0, z}, {0.01, 0.01, z}}
                      : circleContour(0, 0, 0.03, z, 48));
         }
         writeRois(path, {roi});
       }},
      {"rtstruct_truncated.dcm",
       [](const std::string& path) {
         core::RtStructureSet set;
         core::RtStructRoi liver;
         liver.number = 1;
         liver.name = "liver";
         for (int k = 0; k < 5; ++k) liver.contours.push_back(squareContour(0.12, 0.005 * k));
         set.rois = {liver};
         core::writeRtStruct(path, set);
         const std::string bytes = readFile(path);
         writeFile(path, bytes.substr(0, bytes.size() * 2 / 3));
       }},
  };
  return g;
}
#endif

/// Writes every generated input into `dir` (an existing directory).
inline void writeGeneratedInputs(const std::string& dir) {
  for (const auto& [name, make] : generators()) writeFile(dir + "/" + name, make());
#ifdef POM_CORPUS_HAVE_RTSTRUCT
  for (const auto& [name, make] : fileGenerators()) make(dir + "/" + name);
#endif
}

}  // namespace pom_corpus

#include "particle_organ_model/core/mesh/mesh_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"

using namespace particle_organ_model::core;

namespace {

TEST(MeshIo, LengthUnits) {
  EXPECT_EQ(parseLengthUnit("mm"), LengthUnit::kMillimetre);
  EXPECT_EQ(parseLengthUnit("CM"), LengthUnit::kCentimetre);
  EXPECT_EQ(parseLengthUnit("metres"), LengthUnit::kMetre);
  EXPECT_THROW(parseLengthUnit("inch"), InvalidArgument);
  // The one message every reader of a `units` field gives (scene keys, ~reconstruct, NamedMesh,
  // observation files).
  try {
    parseLengthUnit("inch");
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "unknown units 'inch' (expected mm, cm or m)");
  }
  for (LengthUnit u : {LengthUnit::kMillimetre, LengthUnit::kCentimetre, LengthUnit::kMetre})
    EXPECT_EQ(parseLengthUnit(lengthUnitName(u)), u);
  EXPECT_DOUBLE_EQ(metresPerUnit(LengthUnit::kMillimetre), 1e-3);
  EXPECT_DOUBLE_EQ(metresPerUnit(LengthUnit::kCentimetre), 1e-2);
  EXPECT_DOUBLE_EQ(metresPerUnit(LengthUnit::kMetre), 1.0);
  EXPECT_STREQ(lengthUnitName(LengthUnit::kCentimetre), "cm");
}

// Each format written, read back through assimp and validated: the same mesh and volume.
TEST(MeshIo, EveryFormatLoadsWithTheSameVolume) {
  pom_test::TempDir dir;
  const TriangleMesh torus = makeTorus(0.06, 0.02, 48, 24, Vec3(0.01, 0.02, -0.03));
  const double v = signedVolume(torus), a = surfaceArea(torus);
  const struct {
    const char* file;
    MeshFileFormat format;
  } cases[] = {{"t_bin.stl", MeshFileFormat::kStlBinary},
               {"t_ascii.stl", MeshFileFormat::kStlAscii},
               {"t.obj", MeshFileFormat::kObj},
               {"t.ply", MeshFileFormat::kPly},
               {"t.off", MeshFileFormat::kOff}};
  for (const auto& c : cases) {
    const std::string path = dir.file(c.file);
    writeMeshFile(path, torus, c.format);  // mm
    const LoadedMesh lm = loadMesh(path);  // mm is the default
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(lm.report.usable()) << lm.report.text();
    EXPECT_TRUE(lm.report.closed);
    EXPECT_EQ(lm.report.vertices, torus.vertices.size());
    EXPECT_EQ(lm.report.triangles, torus.triangles.size());
    EXPECT_EQ(lm.report.genus, 1);
    EXPECT_FALSE(lm.report.flipped);
    // float32 storage in STL/PLY (and assimp's float): relative error ~1e-7.
    EXPECT_NEAR(lm.report.volume_m3, v, 1e-5 * v);
    EXPECT_NEAR(lm.report.area_m2, a, 1e-5 * a);
  }
}

TEST(MeshIo, StlHasNoSharedVerticesUntilMerged) {
  pom_test::TempDir dir;
  const TriangleMesh s = makeIcosphere(0.03, 2);
  writeMeshFile(dir.file("s.stl"), s);
  const TriangleMesh raw = readMeshFile(dir.file("s.stl"));
  EXPECT_EQ(raw.triangles.size(), s.triangles.size());
  EXPECT_EQ(raw.vertices.size(), 3 * s.triangles.size());
  const LoadedMesh lm = loadMesh(dir.file("s.stl"));
  EXPECT_EQ(lm.report.merged_vertices, 3 * s.triangles.size() - s.vertices.size());
  EXPECT_EQ(lm.mesh.vertices.size(), s.vertices.size());
}

TEST(MeshIo, UnitsScaleCorrectly) {
  pom_test::TempDir dir;
  const TriangleMesh box = makeBox(Vec3(0, 0, 0), Vec3(0.01, 0.02, 0.03));  // metres
  writeMeshFile(dir.file("b.obj"), box, LengthUnit::kMetre);                // numbers 0.01 ...
  MeshLoadOptions o;
  for (LengthUnit u : {LengthUnit::kMillimetre, LengthUnit::kCentimetre, LengthUnit::kMetre}) {
    o.read.units = u;
    const LoadedMesh lm = loadMesh(dir.file("b.obj"), o);
    const double s = metresPerUnit(u);
    EXPECT_NEAR(lm.report.volume_m3, 6e-6 * s * s * s, 1e-6 * 6e-6 * s * s * s);
    EXPECT_NEAR(lm.report.area_m2, 2.2e-3 * s * s, 1e-6 * 2.2e-3 * s * s);
    EXPECT_NEAR(lm.report.bbox_m.max.z(), 0.03 * s, 1e-7 * s);
  }
  // Written in mm, read in mm: the original metres back.
  writeMeshFile(dir.file("b_mm.off"), box);
  const LoadedMesh back = loadMesh(dir.file("b_mm.off"));
  EXPECT_NEAR(back.report.bbox_m.max.y(), 0.02, 1e-9);
}

TEST(MeshIo, RigidTransformIntoThePatientFrame) {
  pom_test::TempDir dir;
  writeMeshFile(dir.file("b.ply"), makeBox(Vec3(0, 0, 0), Vec3(0.01, 0.02, 0.03)));
  MeshLoadOptions o;
  o.transform = Isometry3::Identity();
  o.transform.rotate(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  o.transform.pretranslate(Vec3(1, 2, 3));
  const LoadedMesh lm = loadMesh(dir.file("b.ply"), o);
  EXPECT_TRUE(lm.report.bbox_m.min.isApprox(Vec3(1 - 0.02, 2, 3), 1e-6));
  EXPECT_TRUE(lm.report.bbox_m.max.isApprox(Vec3(1, 2.01, 3.03), 1e-6));
  EXPECT_NEAR(lm.report.volume_m3, 6e-6, 1e-11);
  o.transform.linear() *= 2.0;  // not rigid
  EXPECT_THROW(loadMesh(dir.file("b.ply"), o), InvalidArgument);
}

TEST(MeshIo, MissingFileIsFileNotFound) {
  try {
    readMeshFile("/nonexistent/liver.stl");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFileNotFound);
    EXPECT_NE(std::string(e.what()).find("liver.stl"), std::string::npos);
  }
}

TEST(MeshIo, NotAMeshIsParseError) {
  pom_test::TempDir dir;
  {
    std::ofstream f(dir.file("notes.stl"));
    f << "this is not a mesh, just some words\n";
  }
  {
    std::ofstream f(dir.file("notes.txt"));
    f << "hello\n";
  }
  for (const char* name : {"notes.stl", "notes.txt"}) {
    try {
      readMeshFile(dir.file(name));
      FAIL() << name;
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    } catch (const MeshDefect& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  std::ofstream(dir.file("empty.obj")).close();
  EXPECT_THROW(readMeshFile(dir.file("empty.obj")), ParseError);
}

TEST(MeshIo, TruncatedBinaryStlIsRefused) {
  pom_test::TempDir dir;
  writeMeshFile(dir.file("s.stl"), makeIcosphere(0.03, 2));
  std::string bytes;
  {
    std::ifstream f(dir.file("s.stl"), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  {
    std::ofstream f(dir.file("cut.stl"), std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  // Regression: assimp said only "Failed to determine STL storage representation".
  try {
    readMeshFile(dir.file("cut.stl"));
    FAIL() << "accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated binary STL '" + dir.file("cut.stl") +
                                         "': header says 320 triangles (16084 bytes) but the "
                                         "file has 8042 bytes"),
              std::string::npos)
        << e.what();
  }
  const auto expectMessage = [&](const std::string& name, const std::string& content,
                                 const std::string& message) {
    {
      std::ofstream f(dir.file(name), std::ios::binary);
      f.write(content.data(), static_cast<std::streamsize>(content.size()));
    }
    try {
      readMeshFile(dir.file(name));
      FAIL() << name << " accepted";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  };
  expectMessage("long.stl", bytes + "xy",
                "binary STL '" + dir.file("long.stl") +
                    "': header says 320 triangles (16084 bytes) but the file has 16086 bytes");
  expectMessage("header.stl", bytes.substr(0, 60), "60 bytes, less than the 84-byte header");
  // A binary header may start with "solid": the count and the floats are not text.
  std::string solid = bytes;
  solid.replace(0, 10, "solid head");
  expectMessage("solid_cut.stl", solid.substr(0, 1000),
                "header says 320 triangles (16084 bytes) but the file has 1000 bytes");
  expectMessage("words.stl", "this is not a mesh, just some words\n",
                "is not an STL file: it is text but does not start with \"solid\"");
  // Intact files still load, binary with a "solid" header included.
  {
    std::ofstream f(dir.file("solid.stl"), std::ios::binary);
    f.write(solid.data(), static_cast<std::streamsize>(solid.size()));
  }
  EXPECT_EQ(readMeshFile(dir.file("solid.stl")).triangles.size(), 320u);
}

// The allow-list before assimp: only STL, OBJ, PLY and OFF files whose content is of the format
// their extension names reach it; other formats only when listed in extra_formats.
TEST(MeshIo, OnlyAllowedFormatsReachAssimp) {
  pom_test::TempDir dir;
  const auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream f(dir.file(name), std::ios::binary);
    f.write(content.data(), static_cast<std::streamsize>(content.size()));
    return dir.file(name);
  };
  const auto refusal = [&](const std::string& path, const MeshReadOptions& o = {}) {
    try {
      readMeshFile(path, o);
    } catch (const ParseError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  // A Quake MD3 header (one of assimp's importers with heap-overflow CVEs), under its own
  // extension and disguised as OBJ.
  const std::string md3 = std::string("IDP3\x0f\0\0\0", 8) + std::string(200, '\0');
  const std::string p_md3 = write("model.md3", md3);
  EXPECT_EQ("mesh file '" + p_md3 +
                "': extension '.md3' is not an allowed mesh format (STL, OBJ, PLY and OFF are "
                "read; other assimp formats only when listed in extra_formats, the node's "
                "~extra_mesh_formats)",
            refusal(p_md3));
  EXPECT_EQ("mesh file '" + dir.file("model.obj") + "' is not an OBJ file: it is not text",
            refusal(write("model.obj", md3)));
  EXPECT_EQ("mesh file '" + dir.file("md5.obj") +
                "' is not an OBJ file: line 2 starts with 'MD5Version', not an OBJ keyword",
            refusal(write("md5.obj", "# exported\nMD5Version 10\ncommandline \"\"\n")));
  EXPECT_EQ(
      "mesh file '" + dir.file("none.obj") + "' is not an OBJ file: it has no vertex ('v') line",
      refusal(write("none.obj", "# only a comment\no thing\n")));
  EXPECT_EQ("mesh file '" + dir.file("lwo.ply") +
                "' is not a PLY file: it does not start with the line \"ply\"",
            refusal(write("lwo.ply", "FORM\0\0\0\x10LWO2")));
  EXPECT_EQ("mesh file '" + dir.file("ac.off") +
                "' is not an OFF file: its first word is 'AC3Db', not OFF",
            refusal(write("ac.off", "AC3Db\nMATERIAL \"\" rgb 1 1 1\n")));
  const std::string p_none = write("noext", "v 0 0 0\n");
  EXPECT_EQ("mesh file '" + p_none +
                "': no extension is not an allowed mesh format (STL, OBJ, PLY and OFF are read; "
                "other assimp formats only when listed in extra_formats, the node's "
                "~extra_mesh_formats)",
            refusal(p_none));
  // assimp's RAW format (one triangle of 9 numbers a line): refused unless listed.
  const std::string raw = write("tet.raw",
                                "0 0 0 0 10 0 10 0 0\n0 0 0 0 0 10 0 10 0\n"
                                "0 0 0 10 0 0 0 0 10\n10 0 0 0 10 0 0 0 10\n");
  EXPECT_NE(std::string::npos, refusal(raw).find("extension '.raw' is not an allowed mesh format"));
  MeshReadOptions o;
  o.extra_formats = {"raw"};
  EXPECT_EQ(4u, readMeshFile(raw, o).triangles.size());
  // The four formats still load (the OBJ with comments, groups and a material reference).
  EXPECT_EQ(1u, readMeshFile(write("tri.obj",
                                   "# a triangle\nmtllib none.mtl\no t\ng g\n"
                                   "v 0 0 0\nv 1 0 0\nv 0 1 0\ns off\nf 1 2 3\n"))
                    .triangles.size());
  EXPECT_EQ(1u, readMeshFile(write("tri.off",
                                   "# header\nOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n"
                                   "3 0 1 2\n"))
                    .triangles.size());
  // Bad extra_formats entries are named.
  for (const std::string bad : {".dae", "DAE", "", "stl"}) {
    MeshReadOptions b;
    b.extra_formats = {bad};
    try {
      b.validate();
      ADD_FAILURE() << "'" << bad << "' accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string::npos, std::string(e.what()).find("extra_formats entry '" + bad + "'"))
          << e.what();
    }
  }
}

// Regression: one NaN coordinate was printed as (nan, nan, nan) and an infinite one as -nan (the
// node transform multiplied them into the other coordinates). The actual coordinates are printed,
// in the file's units, and the bad ones named.
TEST(MeshIo, NonFiniteCoordinateIsNamed) {
  pom_test::TempDir dir;
  const auto report = [&](const std::string& name, const std::string& vertex) {
    {
      std::ofstream f(dir.file(name));
      f << "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex " << vertex
        << "\n   vertex 0 10 0\n  endloop\n endfacet\nendsolid t\n";
    }
    const LoadedMesh lm = loadMesh(dir.file(name));
    EXPECT_FALSE(lm.report.usable());
    return lm.report.errors.empty() ? std::string() : lm.report.errors[0];
  };
  EXPECT_EQ(report("nan.stl", "-20 nan 10"),
            "nan.stl has a non-finite coordinate at vertex 1 (-20, nan, 10 in mm): y is NaN; "
            "refused");
  EXPECT_EQ(report("inf.stl", "inf -inf 12.5"),
            "inf.stl has a non-finite coordinate at vertex 1 (inf, -inf, 12.5 in mm): x is +Inf, "
            "y is -Inf; refused");
}

TEST(MeshIo, LimitsAreEnforced) {
  pom_test::TempDir dir;
  writeMeshFile(dir.file("s.stl"), makeIcosphere(0.03, 2));  // 320 triangles, 16084 bytes
  MeshReadOptions o;
  o.max_triangles = 319;
  EXPECT_THROW(readMeshFile(dir.file("s.stl"), o), LimitExceeded);
  o.max_triangles = 320;
  EXPECT_NO_THROW(readMeshFile(dir.file("s.stl"), o));
  o.max_file_bytes = 1000;
  EXPECT_THROW(readMeshFile(dir.file("s.stl"), o), LimitExceeded);
  o.max_file_bytes = 0;
  EXPECT_THROW(readMeshFile(dir.file("s.stl"), o), InvalidArgument);
}

// OFF and PLY headers declare their counts: a tiny file declaring 10^9 faces is refused before the
// importer allocates for them, and so is a file too small for what its header declares.
TEST(MeshIo, DeclaredCountsAreCheckedBeforeLoading) {
  pom_test::TempDir dir;
  const TriangleMesh ico = makeIcosphere(0.03, 2);  // 162 vertices, 320 triangles
  for (const char* ext : {"off", "ply"}) {
    const std::string f = dir.file(std::string("s.") + ext);
    writeMeshFile(f, ico);
    MeshReadOptions o;
    o.max_triangles = 320;
    EXPECT_EQ(readMeshFile(f, o).triangles.size(), 320u) << ext;
    o.max_triangles = 319;
    try {
      readMeshFile(f, o);
      ADD_FAILURE() << ext << ": 320 declared faces accepted with max_triangles = 319";
    } catch (const LimitExceeded& e) {
      EXPECT_NE(std::string(e.what()).find("declares 320 faces, more than max_triangles = 319"),
                std::string::npos)
          << e.what();
    }
    // Cut after the header and a few elements: truncated, naming the declared counts.
    std::string bytes;
    {
      std::ifstream in(f, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    const std::string cut = dir.file(std::string("cut.") + ext);
    {
      std::ofstream out(cut, std::ios::binary);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 4));
    }
    try {
      readMeshFile(cut);
      ADD_FAILURE() << ext << ": a quarter of the file accepted";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find("declares 162 vertices and 320 faces"),
                std::string::npos)
          << e.what();
    }
  }
  {
    std::ofstream out(dir.file("neg.off"));
    out << "OFF\n-3 1 0\n0 0 0\n";
  }
  EXPECT_THROW(readMeshFile(dir.file("neg.off")), ParseError);
}

TEST(MeshIo, NanInBinaryStlIsRefusedNamingTheVertex) {
  pom_test::TempDir dir;
  TriangleMesh s = makeIcosphere(0.03, 1);
  s.vertices[s.triangles[5][1]].x() = std::nan("");
  writeMeshFile(dir.file("nan.stl"), s);
  const LoadedMesh lm = loadMesh(dir.file("nan.stl"));
  ASSERT_FALSE(lm.report.usable());
  EXPECT_NE(lm.report.errors[0].find("nan.stl"), std::string::npos);
  EXPECT_NE(lm.report.errors[0].find("NaN"), std::string::npos);
  EXPECT_NE(lm.report.errors[0].find("vertex 16"), std::string::npos) << lm.report.errors[0];
  EXPECT_THROW(MeshBoundary::load(dir.file("nan.stl")), MeshDefect);
}

TEST(MeshIo, WriterRefusesBadInput) {
  pom_test::TempDir dir;
  TriangleMesh m;
  m.vertices = {Vec3(0, 0, 0)};
  m.triangles = {{0, 1, 2}};
  EXPECT_THROW(writeMeshFile(dir.file("x.stl"), m), InvalidArgument);
  EXPECT_THROW(writeMeshFile(dir.file("x.vtk"), makeIcosphere(1, 0)), InvalidArgument);
  EXPECT_THROW(writeMeshFile("/nonexistent/dir/x.stl", makeIcosphere(1, 0)), Error);
}

TEST(MeshIo, LoadedBoundaryAnswersQueries) {
  pom_test::TempDir dir;
  writeMeshFile(dir.file("s.obj"), makeIcosphere(0.05, 3));
  const auto b = MeshBoundary::load(dir.file("s.obj"));
  EXPECT_TRUE(b->inside(Vec3(0, 0, 0)));
  EXPECT_NEAR(b->signedDistance(Vec3(0.1, 0, 0)), 0.05, 1e-3);
  EXPECT_NE(b->describe().find("s.obj"), std::string::npos);
}

}  // namespace

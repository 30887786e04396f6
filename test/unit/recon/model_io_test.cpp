#include "particle_organ_model/core/recon/model_io.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <vector>

#include "particle_organ_model/core/common/bounded_read.hpp"
#include "recon_test_shapes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

OrganReconstruction smallModel() {
  auto sphere = std::make_shared<test::TestSphere>(Vec3(0, 0, 0), 0.02);
  ReconstructionOptions o;
  o.precision = 0.004;
  o.seed = 3;
  OrganReconstruction rec = reconstruct(sphere, o);
  rec.units = LengthUnit::kMillimetre;
  // Non-trivial values in every field so that the round trip is checked for all of them.
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    rec.particles.velocity[i] = Vec3(1e-3 * i, -2.5, 0.125);
    rec.particles.force[i] = Vec3(-1.0 / (i + 1), 3.0, 1e-300);
    rec.particles.zone[i] = static_cast<std::int32_t>(i % 3);
    rec.particles.organ[i] = 1;
  }
  return rec;
}

void expectSame(const OrganReconstruction& a, const OrganReconstruction& b) {
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    EXPECT_EQ(a.particles.position[i], b.particles.position[i]);
    EXPECT_EQ(a.particles.velocity[i], b.particles.velocity[i]);
    EXPECT_EQ(a.particles.force[i], b.particles.force[i]);
    EXPECT_EQ(a.particles.mass[i], b.particles.mass[i]);
    EXPECT_EQ(a.particles.radius[i], b.particles.radius[i]);
    EXPECT_EQ(a.particles.layer[i], b.particles.layer[i]);
    EXPECT_EQ(a.particles.organ[i], b.particles.organ[i]);
    EXPECT_EQ(a.particles.zone[i], b.particles.zone[i]);
    EXPECT_EQ(a.particles.flags[i], b.particles.flags[i]);
  }
  ASSERT_EQ(a.layers.size(), b.layers.size());
  for (std::size_t l = 0; l < a.layers.size(); ++l) {
    EXPECT_EQ(a.layers[l].name, b.layers[l].name);
    EXPECT_EQ(a.layers[l].radius, b.layers[l].radius);
    EXPECT_EQ(a.layers[l].band_min, b.layers[l].band_min);
    EXPECT_EQ(a.layers[l].band_max, b.layers[l].band_max);
    EXPECT_EQ(a.layers[l].lj_e, b.layers[l].lj_e);
    EXPECT_EQ(a.layers[l].density, b.layers[l].density);
    EXPECT_EQ(a.report.layers[l].count, b.report.layers[l].count);
  }
  EXPECT_EQ(a.surface.vertices, b.surface.vertices);
  EXPECT_EQ(a.surface.triangles, b.surface.triangles);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.options.seed, b.options.seed);
  EXPECT_EQ(a.options.precision, b.options.precision);
  EXPECT_EQ(a.options.max_particles, b.options.max_particles);
  EXPECT_EQ(a.report.coverage_max, b.report.coverage_max);
  EXPECT_EQ(a.report.min_pair_ratio, b.report.min_pair_ratio);
  EXPECT_EQ(a.report.iterations, b.report.iterations);
  EXPECT_EQ(a.report.precision_met, b.report.precision_met);
}

TEST(ModelIo, RoundTripIsIdentical) {
  const OrganReconstruction rec = smallModel();
  ASSERT_GT(rec.particles.size(), 10u);
  const std::string bytes = encodeModel(rec);
  const OrganReconstruction back = decodeModel(bytes);
  expectSame(rec, back);
  EXPECT_EQ(back.boundary, nullptr);
  // And through a file, byte for byte.
  const std::string path = ::testing::TempDir() + "/model_io_test.pom";
  saveModel(rec, path);
  expectSame(rec, loadModel(path));
  EXPECT_EQ(encodeModel(loadModel(path)), bytes);
  std::remove(path.c_str());
}

TEST(ModelIo, TruncatedFilesAreRefusedAtEveryLength) {
  const std::string bytes = encodeModel(smallModel());
  // Every prefix (sampled) must be refused with a ParseError, never crash.
  for (std::size_t len = 0; len < bytes.size(); len += 1 + len / 7) {
    EXPECT_THROW(decodeModel(bytes.substr(0, len)), ParseError) << "length " << len;
  }
  EXPECT_THROW(decodeModel(bytes + "x"), ParseError);
}

TEST(ModelIo, TruncatedModelFileIsAParseErrorOnLoad) {
  const std::string bytes = encodeModel(smallModel());
  const std::string path = ::testing::TempDir() + "/model_io_truncated.pom";
  for (const double f : {0.0, 0.01, 0.1, 0.3, 0.5, 0.77, 0.99}) {
    const std::size_t len = static_cast<std::size_t>(f * bytes.size());
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out.write(bytes.data(), static_cast<std::streamsize>(len));
    }
    try {
      loadModel(path);
      ADD_FAILURE() << "a model file cut at " << len << " of " << bytes.size() << " was loaded";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find("model_io_truncated.pom"), std::string::npos)
          << e.what();
    }
  }
  std::remove(path.c_str());
}

TEST(ModelIo, SaveKilledMidWriteLeavesThePreviousFileLoadable) {
  // A model of ~10 MB, written by a child process again and again (saveModel's atomic write,
  // each write flushed to disk) until it is killed with SIGKILL, at a different point each time.
  // The file must always load and be the model (the old or the new copy, both the same), never
  // a part of one: the temporary file is renamed only once complete.
  OrganReconstruction big = smallModel();
  const ParticleSet one = big.particles;
  for (int k = 0; big.particles.size() < 100000; ++k) {
    for (std::size_t i = 0; i < one.size(); ++i) {
      big.particles.add(one.position[i] + Vec3(0.05 * (k + 1), 0, 0), one.radius[i], one.mass[i],
                        one.organ[i], one.layer[i]);
    }
  }
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / ("model_io_kill_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "model.pom").string();
  saveModel(big, path);
  const std::string bytes = encodeModel(big);
  int killed_while_writing = 0;
  const int rounds = 8;
  for (int round = 0; round < rounds; ++round) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (;;) writeFileAtomically(path, bytes, "model file");  // until killed
    }
    usleep(static_cast<useconds_t>(3000 + 11000 * round));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status));
    std::size_t leftovers = 0;  // the killed write's temporary file
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().filename() != "model.pom") {
        ++leftovers;
        EXPECT_EQ(e.path().filename().string().rfind(".model.pom.tmp.", 0), 0u) << e.path();
        std::filesystem::remove(e.path());
      }
    }
    killed_while_writing += leftovers > 0 ? 1 : 0;
    EXPECT_EQ(encodeModel(loadModel(path)), bytes) << "round " << round;
  }
  std::cout << bytes.size() << " bytes; killed during a write in " << killed_while_writing << " of "
            << rounds << " rounds\n";
  EXPECT_GT(killed_while_writing, 0) << "no kill landed in a write: the test showed nothing";
  std::filesystem::remove_all(dir);
}

TEST(ModelIo, CorruptedBytesAreRefused) {
  const std::string bytes = encodeModel(smallModel());
  for (std::size_t pos : {std::size_t(0), std::size_t(9), std::size_t(30), bytes.size() / 2,
                          bytes.size() - 9, bytes.size() - 1}) {
    std::string bad = bytes;
    bad[pos] = static_cast<char>(bad[pos] ^ 0x5a);
    EXPECT_THROW(decodeModel(bad), ParseError) << "byte " << pos;
  }
}

TEST(ModelIo, NanIsRefusedEvenWithAValidChecksum) {
  OrganReconstruction rec = smallModel();
  rec.particles.position[1].y() = std::numeric_limits<double>::quiet_NaN();
  const std::string bytes = encodeModel(rec);
  try {
    decodeModel(bytes);
    FAIL() << "NaN accepted";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("position[1]"), std::string::npos) << e.what();
  }
  rec = smallModel();
  rec.particles.layer[0] = 7;
  EXPECT_THROW(decodeModel(encodeModel(rec)), ParseError);
  rec = smallModel();
  rec.surface.triangles[0][1] = -1;
  EXPECT_THROW(decodeModel(encodeModel(rec)), ParseError);
}

/// Overwrites the f64 stored after the first field name `key` and recomputes the checksum, so
/// that the value reaches the validation behind it.
std::string withField(const OrganReconstruction& rec, const std::string& key, double v) {
  std::string b = encodeModel(rec);
  std::string needle(4, '\0');
  const auto len = static_cast<std::uint32_t>(key.size());
  std::memcpy(&needle[0], &len, 4);
  needle += key;
  const std::size_t at = b.find(needle, 24);
  EXPECT_NE(at, std::string::npos) << key;
  std::memcpy(&b[at + needle.size()], &v, 8);
  std::uint64_t n = 0;
  std::memcpy(&n, b.data() + 16, 8);
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64 over the payload, as model_io writes it
  for (std::uint64_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(b[24 + i]);
    h *= 0x100000001b3ULL;
  }
  std::memcpy(&b[24 + n], &h, 8);
  return b;
}

std::string decodeError(const std::string& bytes) {
  try {
    decodeModel(bytes, "m.pom");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "accepted";
}

// Regression (UBSan): a double from the file was cast to an int / size_t / bool field
// before any check (static_cast<int>(1e300) is undefined behaviour).
TEST(ModelIo, IntegerFieldsOutOfRangeAreRefusedBeforeTheCast) {
  const OrganReconstruction rec = smallModel();
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* key;
    double v;
    const char* message;
  };
  for (const Case& c : std::vector<Case>{
           {"threads", 1e300, "options.threads = 1e+300 is out of range [-2147483648, 2147483647]"},
           {"threads", 2147483648.0, "options.threads = 2147483648 is out of range"},
           {"threads", -inf, "options.threads is infinite"},  // Reader::f64 refuses these first
           {"threads", nan, "options.threads is NaN"},
           {"threads", 2.5, "options.threads = 2.5 is not an integer"},
           {"max_steps", -1.0, "options.max_steps = -1 is out of range [0, 18446744073709551615]"},
           {"max_steps", 18446744073709551616.0, "options.max_steps = 18446744073709551616 is out"},
           {"check_plausible_size", 0.5, "options.check_plausible_size = 0.5 is not a boolean"},
           {"particles", -3.0, "report.particles = -3 is out of range"},
           {"precision_met", 0.5, "report.precision_met = 0.5 is not a boolean (0 or 1)"},
       }) {
    const std::string what = decodeError(withField(rec, c.key, c.v));
    EXPECT_NE(what.find(c.message), std::string::npos) << c.key << ": " << what;
  }
  // The largest values that fit are stored exactly.
  const OrganReconstruction back = decodeModel(withField(rec, "max_relax_steps", 2147483647.0));
  EXPECT_EQ(back.options.max_relax_steps, 2147483647);
  EXPECT_EQ(decodeModel(withField(rec, "max_steps", 9007199254740992.0)).options.max_steps,
            9007199254740992u);
}

TEST(ModelIo, UnknownVersionIsRefused) {
  std::string bytes = encodeModel(smallModel());
  bytes[8] = 2;
  try {
    decodeModel(bytes);
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("version 2"), std::string::npos) << e.what();
  }
}

TEST(ModelIo, CsvAndPlyHaveOneRowPerParticle) {
  const OrganReconstruction rec = smallModel();
  std::ostringstream csv;
  exportCsv(rec, csv);
  std::istringstream in(csv.str());
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("x,y,z,radius,layer", 0), 0u);
  std::size_t rows = 0;
  double x, y, z, r;
  while (std::getline(in, line)) {
    ++rows;
    char c;
    std::istringstream row(line);
    row >> x >> c >> y >> c >> z >> c >> r;
    if (rows == 1) {
      EXPECT_NEAR(x, rec.particles.position[0].x(), 1e-15);
      EXPECT_EQ(r, rec.particles.radius[0]);
    }
  }
  EXPECT_EQ(rows, rec.particles.size());
  std::ostringstream ply;
  exportPly(rec, ply);
  EXPECT_NE(ply.str().find("element vertex " + std::to_string(rec.particles.size()) + "\n"),
            std::string::npos);
  EXPECT_THROW(writeModelFile(rec, ::testing::TempDir() + "/x.txt"), InvalidArgument);
  EXPECT_THROW(loadModel("/nonexistent/dir/model.pom"), Error);
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model

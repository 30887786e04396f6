// bounded_read.hpp: whole-file reads with the size bounded before reading.
#include "particle_organ_model/core/common/bounded_read.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace core = particle_organ_model::core;
namespace fs = std::filesystem;

namespace {

class BoundedRead : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/pom_bounded_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string p = dir_ + "/" + name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  /// The code and message of what readRegularFile throws ("" when it does not).
  std::string thrown(const std::string& path, std::uint64_t limit, core::ErrorCode* code) {
    try {
      core::readRegularFile(path, limit, "test file");
    } catch (const core::Error& e) {
      *code = e.code();
      return e.what();
    }
    return "";
  }
  std::string dir_;
};

TEST_F(BoundedRead, ReadsExactlyTheBytes) {
  std::string bytes(70000, 'a');  // more than the read buffer
  bytes[3] = '\0';
  bytes.back() = 'z';
  const auto got = core::readRegularFile(write("f", bytes), 70000, "test file");
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(*got, bytes);
  const auto empty = core::readRegularFile(write("e", ""), 0, "test file");
  ASSERT_TRUE(empty.has_value());
  EXPECT_EQ(*empty, "");
}

TEST_F(BoundedRead, LimitIsInclusiveAndNamed) {
  const std::string p = write("f", std::string(1001, 'x'));
  EXPECT_TRUE(core::readRegularFile(p, 1001, "test file").has_value());
  core::ErrorCode code = core::ErrorCode::kOk;
  const std::string why = thrown(p, 1000, &code);
  EXPECT_EQ(code, core::ErrorCode::kLimitExceeded);
  EXPECT_NE(why.find("test file '" + p + "' has 1001 bytes, more than the limit 1000"),
            std::string::npos)
      << why;
}

TEST_F(BoundedRead, MissingIsNullopt) {
  EXPECT_FALSE(core::readRegularFile(dir_ + "/nope", 10, "test file").has_value());
}

TEST_F(BoundedRead, DirectoriesDevicesAndPipesAreRefusedWithoutReading) {
  mkfifo((dir_ + "/fifo").c_str(), 0600);  // opening it for reading would block forever
  for (const std::string& p :
       {dir_, std::string("/dev/zero"), std::string("/dev/urandom"), dir_ + "/fifo"}) {
    core::ErrorCode code = core::ErrorCode::kOk;
    const std::string why = thrown(p, 1u << 20, &code);
    EXPECT_EQ(code, core::ErrorCode::kFileNotFound) << p;
    EXPECT_NE(why.find("is not a regular file"), std::string::npos) << why;
  }
}

TEST_F(BoundedRead, SymlinksToRegularFilesAreFollowed) {
  const std::string target = write("t", "contents");
  const std::string link = dir_ + "/link";
  ASSERT_EQ(symlink(target.c_str(), link.c_str()), 0);
  const auto got = core::readRegularFile(link, 100, "test file");
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(*got, "contents");
  const std::string dev_link = dir_ + "/zero";
  ASSERT_EQ(symlink("/dev/zero", dev_link.c_str()), 0);
  core::ErrorCode code = core::ErrorCode::kOk;
  thrown(dev_link, 100, &code);
  EXPECT_EQ(code, core::ErrorCode::kFileNotFound);
}

}  // namespace

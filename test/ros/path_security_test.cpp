// Resolution of file URIs: package:// and allowed directories only (no ROS master needed).
#include "particle_organ_model/ros/path_security.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace core = particle_organ_model::core;
using particle_organ_model_ros::PathUse;
using particle_organ_model_ros::resolveAllowedPath;

namespace {

class PathSecurity : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/pom_path_test_XXXXXX";
    ASSERT_NE(nullptr, ::mkdtemp(tmpl));
    root_ = tmpl;
    allowed_ = root_ + "/allowed";
    outside_ = root_ + "/outside";
    ASSERT_EQ(0, ::mkdir(allowed_.c_str(), 0755));
    ASSERT_EQ(0, ::mkdir(outside_.c_str(), 0755));
    ASSERT_EQ(0, ::mkdir((allowed_ + "/sub").c_str(), 0755));
    ASSERT_EQ(0, ::mkdir((allowed_ + "X").c_str(), 0755));
    write(allowed_ + "/sub/ok.stl", 100);
    write(outside_ + "/secret.stl", 10);
    ASSERT_EQ(0, ::symlink((outside_ + "/secret.stl").c_str(), (allowed_ + "/link.stl").c_str()));
    ASSERT_EQ(0, ::symlink(outside_.c_str(), (allowed_ + "/dirlink").c_str()));
    ASSERT_EQ(
        0, ::symlink((allowed_ + "/sub/ok.stl").c_str(), (allowed_ + "/inner_link.stl").c_str()));
  }
  void TearDown() override {
    const std::string cmd_free_cleanup[] = {allowed_ + "/inner_link.stl", allowed_ + "/dirlink",
                                            allowed_ + "/link.stl",       allowed_ + "/sub/ok.stl",
                                            outside_ + "/secret.stl",     allowed_ + "/out.pom"};
    for (const auto& f : cmd_free_cleanup) ::unlink(f.c_str());
    ::rmdir((allowed_ + "/sub").c_str());
    ::rmdir(allowed_.c_str());
    ::rmdir((allowed_ + "X").c_str());
    ::rmdir(outside_.c_str());
    ::rmdir(root_.c_str());
  }
  static void write(const std::string& path, int bytes) {
    std::ofstream f(path);
    f << std::string(static_cast<std::size_t>(bytes), 'x');
  }
  core::ErrorCode codeOf(const std::string& uri, PathUse use = PathUse::kRead,
                         std::uintmax_t max = 1000) {
    try {
      resolveAllowedPath(uri, {allowed_}, use, max);
    } catch (const core::Error& e) {
      last_message_ = e.what();
      return e.code();
    }
    return core::ErrorCode::kOk;
  }
  std::string root_, allowed_, outside_, last_message_;
};

}  // namespace

TEST_F(PathSecurity, FileInsideAnAllowedDirectoryIsAccepted) {
  EXPECT_EQ(allowed_ + "/sub/ok.stl",
            resolveAllowedPath(allowed_ + "/sub/ok.stl", {allowed_}, PathUse::kRead, 1000));
  EXPECT_EQ(allowed_ + "/sub/ok.stl", resolveAllowedPath("file://" + allowed_ + "/sub/ok.stl",
                                                         {allowed_}, PathUse::kRead, 1000));
  // A link that stays inside resolves to its target.
  EXPECT_EQ(allowed_ + "/sub/ok.stl",
            resolveAllowedPath(allowed_ + "/inner_link.stl", {allowed_}, PathUse::kRead, 1000));
  // `..` that stays inside is harmless after canonicalisation.
  EXPECT_EQ(core::ErrorCode::kOk, codeOf(allowed_ + "/sub/../sub/ok.stl"));
}

TEST_F(PathSecurity, EscapesAreRefused) {
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(outside_ + "/secret.stl"));
  EXPECT_NE(std::string::npos, last_message_.find("outside the allowed directories"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "/../outside/secret.stl"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "/link.stl"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "/dirlink/secret.stl"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf("/etc/passwd"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf("relative/path.stl"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf("http://example.com/liver.stl"));
  // A directory is not a regular file.
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "/sub"));
  // Sibling directory with a common prefix ("allowed" vs "allowedX") is outside.
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "X/file.stl", PathUse::kWrite));
}

TEST_F(PathSecurity, MissingAndTooBig) {
  EXPECT_EQ(core::ErrorCode::kFileNotFound, codeOf(allowed_ + "/sub/nothing.stl"));
  EXPECT_EQ(core::ErrorCode::kLimitExceeded, codeOf(allowed_ + "/sub/ok.stl", PathUse::kRead, 99));
  EXPECT_NE(std::string::npos, last_message_.find("100 bytes"));
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf(""));
}

TEST_F(PathSecurity, WritesStayInsideAndNeverFollowLinks) {
  EXPECT_EQ(allowed_ + "/out.pom",
            resolveAllowedPath(allowed_ + "/out.pom", {allowed_}, PathUse::kWrite, 0));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "/link.stl", PathUse::kWrite));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(outside_ + "/new.pom", PathUse::kWrite));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf(allowed_ + "/dirlink/new.pom", PathUse::kWrite));
  EXPECT_EQ(core::ErrorCode::kFileNotFound, codeOf(allowed_ + "/nodir/new.pom", PathUse::kWrite));
  EXPECT_EQ(core::ErrorCode::kAccessDenied,
            codeOf("package://particle_organ_model/x.pom", PathUse::kWrite));
}

TEST_F(PathSecurity, NoAllowedDirectoryMeansOnlyPackageUris) {
  try {
    resolveAllowedPath(allowed_ + "/sub/ok.stl", {}, PathUse::kRead, 1000);
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_EQ(core::ErrorCode::kAccessDenied, e.code());
  }
}

TEST_F(PathSecurity, PackageUris) {
  // package.xml of this package is a regular file inside it.
  const std::string p =
      resolveAllowedPath("package://particle_organ_model/package.xml", {}, PathUse::kRead, 1 << 20);
  EXPECT_EQ("/package.xml", p.substr(p.size() - 12));
  EXPECT_EQ(core::ErrorCode::kAccessDenied,
            codeOf("package://particle_organ_model/../../../etc/passwd"));
  EXPECT_EQ(core::ErrorCode::kFileNotFound, codeOf("package://no_such_package_xyz/a.stl"));
  EXPECT_EQ(core::ErrorCode::kAccessDenied, codeOf("package://"));
}

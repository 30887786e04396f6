// rostest: the node refuses a bad configuration (unknown key in the patient config, unknown private
// parameter, missing patient_config, a file that does not exist) with a message naming the key, and
// exits with status 1. Runs the node binary (POM_NODE_PATH) as a child process under the rostest
// master and reads what it prints; nothing goes through a shell.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Outcome {
  int status = -1;  // exit status, -1 if killed
  std::string output;
};

// Runs `args` (argv[0] = the binary), collects stdout+stderr, kills it after `timeout_s`.
Outcome run(const std::vector<std::string>& args, double timeout_s = 30.0) {
  int fds[2];
  if (pipe(fds) != 0) return {};
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(fds[1]);
  Outcome out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  fd_set set;
  char buf[4096];
  bool open = true;
  while (open) {
    FD_ZERO(&set);
    FD_SET(fds[0], &set);
    timeval tv{0, 100000};
    if (select(fds[0] + 1, &set, nullptr, nullptr, &tv) > 0) {
      const ssize_t n = read(fds[0], buf, sizeof(buf));
      if (n <= 0) {
        open = false;
      } else {
        out.output.append(buf, static_cast<std::size_t>(n));
      }
    }
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      break;
    }
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  out.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

const std::string kNode = POM_NODE_PATH;
const std::string kDir = std::string(POM_SOURCE_DIR) + "/test/ros/";

}  // namespace

TEST(BadConfig, UnknownKeyInThePatientConfigIsRefusedNamingKeyAndFile) {
  const Outcome o =
      run({kNode, "__name:=bad_key", "_patient_config:=" + kDir + "bad_unknown_key.yaml"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("POM_START_REFUSED")) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("CONFIG_ERROR")) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("stifness")) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("bad_unknown_key.yaml")) << o.output;
}

TEST(BadConfig, UnknownPrivateParameterIsRefusedNamingIt) {
  const Outcome o = run({kNode, "__name:=bad_param",
                         "_patient_config:=" + kDir + "sphere_demo.yaml", "_publish_rat:=10.0"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("/bad_param/publish_rat")) << o.output;
}

TEST(BadConfig, MissingPatientConfigParameterIsRefused) {
  const Outcome o = run({kNode, "__name:=no_config"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("/no_config/patient_config")) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("missing")) << o.output;
}

TEST(BadConfig, PatientConfigThatDoesNotExistIsRefused) {
  const Outcome o =
      run({kNode, "__name:=no_file", "_patient_config:=" + kDir + "no_such_file.yaml"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("no_such_file.yaml")) << o.output;
}

TEST(BadConfig, OutOfRangeParameterIsRefused) {
  const Outcome o = run({kNode, "__name:=bad_rate", "_patient_config:=" + kDir + "sphere_demo.yaml",
                         "_publish_rate:=-5.0"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("publish_rate")) << o.output;
}

TEST(BadConfig, BadMarkerDisplayMeshParametersAreRefusedNamingThem) {
  Outcome o = run({kNode, "__name:=bad_res", "_patient_config:=" + kDir + "sphere_demo.yaml",
                   "_marker_surface_resolution:=-0.01"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos,
            o.output.find("marker option 'surface_resolution' (~marker_surface_resolution) must "
                          "be in [0, 1] m (0: the full surfaces)"))
      << o.output;
  o = run({kNode, "__name:=bad_tri", "_patient_config:=" + kDir + "sphere_demo.yaml",
           "_marker_max_triangles:=2.5"});
  EXPECT_EQ(1, o.status) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("marker_max_triangles")) << o.output;
  EXPECT_NE(std::string::npos, o.output.find("integer")) << o.output;
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// The node never runs for hours on one request and always steps (test/ros/node_reliability.test);
// and node_probe::call on a lost answer and an error answer (NodeProbeCall).
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include "node_probe.hpp"
#include "particle_organ_model/CancelReconstruction.h"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/StatusCode.h"

namespace pom = particle_organ_model;
using node_probe::call;
using node_probe::Latest;

namespace {

const std::string kNode = "/organ_model";
const std::string kBounded = "/organ_model_bounded";
const std::string kUnchecked = "/organ_model_unchecked";  // ~new_organ_overlap_check false

std::size_t blobParticles(const std::string& node) {
  pom::GetModelInfo info;
  info.request.organ = "blob";
  info = call(node, "get_model_info", info);
  EXPECT_EQ(pom::StatusCode::OK, info.response.code) << info.response.message;
  return info.response.states.empty() ? 0 : info.response.states[0].particles;
}

/// The refusals of SurfaceFarFromTheOrganOrMostlyOpenIsRefused.
const std::string kEightyTimesSmaller =
    "INVALID_ARGUMENT: mesh of organ 'blob' encloses 4.04704e-07 m^3, 82.802 times less than the "
    "configured boundary of 'blob' (3.35103e-05 m^3), beyond the factor 5 allowed; set "
    "volume_change_intended if that is meant";
const std::string kMostlyOpen =
    "MESH_DEFECT: blob is mostly open: 3 of its 6 edges are boundary edges (50 %, above the 10 % "
    "allowed): it does not bound an organ";
/// The refusal of blob reconstructed inside kidney (the fill is seeded: the same every run).
const std::string kInsideKidney =
    "INVALID_ARGUMENT: the new model of 'blob' overlaps organ 'kidney' (5 particles, up to 8.73 "
    "mm deep): 5 of its 17 "
    "particles (29.4118 %), above the 25 % a relaxation may move: it lies inside, not against: "
    "the model is refused, the previous one is kept";

pom::Reconstruct::Response reconstruct(const std::string& node, pom::Reconstruct r) {
  r.request.organ = "blob";
  return call(node, "reconstruct", r).response;
}

TEST(NodeReliability, FillFarAboveTheLimitIsRefusedWithTheEstimate) {
  // blob (a 2 cm sphere) at a precision of 0.1 um: ~1e11 particles. Before the estimate, this
  // fill started and ran for hours.
  const std::size_t before = blobParticles(kNode);
  ASSERT_GT(before, 0u);
  pom::Reconstruct r;
  r.request.precision = 1e-7;
  const ros::WallTime t0 = ros::WallTime::now();
  const auto res = reconstruct(kNode, r);
  std::cout << "refused in " << (ros::WallTime::now() - t0).toSec() << " s: " << res.message
            << "\n";
  EXPECT_EQ(pom::StatusCode::LIMIT_EXCEEDED, res.code) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("an estimated ")) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("above max_particles = 2000000")) << res.message;
  EXPECT_EQ(before, blobParticles(kNode));
}

TEST(NodeReliability, FillLongerThanTheBoundIsAbandoned) {
  // At 0.6 mm, blob's fill (about 8000 particles by the estimate, under ~max_particles) takes
  // seconds; organ_model_bounded abandons it after 0.3 s and keeps its model.
  const std::size_t before = blobParticles(kBounded);
  pom::Reconstruct r;
  r.request.precision = 0.0006;
  const auto res = reconstruct(kBounded, r);
  EXPECT_EQ(pom::StatusCode::LIMIT_EXCEEDED, res.code) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("reconstruction of 'blob' abandoned after "))
      << res.message;
  EXPECT_NE(std::string::npos, res.message.find("above ~max_reconstruction_seconds = 0.3 s"))
      << res.message;
  EXPECT_NE(std::string::npos, res.message.find("the previous model is kept")) << res.message;
  EXPECT_EQ(before, blobParticles(kBounded));
}

TEST(NodeReliability, SurfaceFarFromTheOrganOrMostlyOpenIsRefused) {
  const std::size_t before = blobParticles(kNode);
  // A sphere of 2 cm / 80^(1/3) for the 2 cm blob: 1/80 of its volume (an icosphere: a little
  // less), as the open tetrahedron of issue 18 had of the liver.
  pom::Reconstruct small;
  small.request.mesh = node_probe::icosphere(0.02 / std::cbrt(80.0), Eigen::Vector3d(0, 0, 0.25));
  small.request.units = "m";
  auto res = reconstruct(kNode, small);
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, res.code) << res.message;
  EXPECT_EQ(kEightyTimesSmaller, res.message);
  // Said to be intended, the volume is not what refuses it (the precision does not fit).
  small.request.volume_change_intended = true;
  res = reconstruct(kNode, small);
  EXPECT_EQ(std::string::npos, res.message.find("times less than")) << res.message;
  // Three faces of a tetrahedron (the liver request of issue 18).
  pom::Reconstruct open;
  open.request.units = "m";
  open.request.volume_change_intended = true;
  for (const auto& p : {Eigen::Vector3d(0, 0, 0.24), Eigen::Vector3d(0.03, 0, 0.24),
                        Eigen::Vector3d(0, 0.03, 0.24), Eigen::Vector3d(0, 0, 0.27)}) {
    geometry_msgs::Point q;
    q.x = p.x();
    q.y = p.y();
    q.z = p.z();
    open.request.mesh.vertices.push_back(q);
  }
  for (const auto& t : {std::array<uint32_t, 3>{0, 2, 1}, std::array<uint32_t, 3>{0, 1, 3},
                        std::array<uint32_t, 3>{0, 3, 2}}) {
    shape_msgs::MeshTriangle mt;
    mt.vertex_indices = {t[0], t[1], t[2]};
    open.request.mesh.triangles.push_back(mt);
  }
  res = reconstruct(kNode, open);
  EXPECT_EQ(pom::StatusCode::MESH_DEFECT, res.code) << res.message;
  EXPECT_EQ(kMostlyOpen, res.message);
  EXPECT_EQ(before, blobParticles(kNode));
}

/// Waits until ~state lists `organ` among the organs being reconstructed. @return false on timeout.
bool waitUntilReconstructing(Latest<pom::OrganStateArray>& state, const std::string& organ,
                             double timeout) {
  return static_cast<bool>(state.waitFor(ros::Time(0), timeout, [&](const pom::OrganStateArray& s) {
    for (const auto& o : s.reconstructing) {
      if (o == organ) return true;
    }
    return false;
  }));
}

TEST(NodeReliability, CancelNamesUnknownOrgansAndSaysWhenNothingRuns) {
  pom::CancelReconstruction c;
  c.request.organ = "spleen";
  c = call(kNode, "cancel_reconstruction", c);
  EXPECT_EQ(pom::StatusCode::NOT_FOUND, c.response.code) << c.response.message;
  EXPECT_EQ("NOT_FOUND: unknown organ 'spleen' (organs: blob, kidney)", c.response.message);
  c.request.organ = "blob";
  c = call(kNode, "cancel_reconstruction", c);
  EXPECT_EQ(pom::StatusCode::OK, c.response.code) << c.response.message;
  EXPECT_EQ("no reconstruction of 'blob' is running", c.response.message);
  EXPECT_TRUE(c.response.cancelled.empty());
  c.request.organ = "";
  c = call(kNode, "cancel_reconstruction", c);
  EXPECT_EQ("no reconstruction is running", c.response.message);
}

TEST(NodeReliability, CancelledFillAnswersWithinASecondAndKeepsTheModel) {
  // At 0.45 mm blob's fill (tens of thousands of particles) takes far longer than a second.
  ros::NodeHandle nh;
  Latest<pom::OrganStateArray> state(nh, kNode + "/state");
  pom::GetModelInfo info;
  info.request.organ = "blob";
  const pom::GetModelInfo before = call(kNode, "get_model_info", info);
  ASSERT_EQ(1u, before.response.reports.size());
  pom::Reconstruct::Response answer;
  std::atomic<bool> answered{false};
  ros::WallTime answered_at;
  std::thread fill([&] {
    pom::Reconstruct r;
    r.request.precision = 0.00045;
    answer = reconstruct(kNode, r);
    answered_at = ros::WallTime::now();
    answered = true;
  });
  ASSERT_TRUE(waitUntilReconstructing(state, "blob", 60.0)) << "blob's fill never started";
  ASSERT_FALSE(answered) << "the fill ended before the cancel: " << answer.message;
  pom::CancelReconstruction c;
  c.request.organ = "blob";
  const ros::WallTime asked = ros::WallTime::now();
  c = call(kNode, "cancel_reconstruction", c);
  fill.join();
  const double seconds = (answered_at - asked).toSec();
  std::cout << "cancelled fill answered " << seconds << " s after the cancel: " << answer.message
            << "\n";
  EXPECT_EQ(pom::StatusCode::OK, c.response.code) << c.response.message;
  EXPECT_EQ("asked the reconstruction of 'blob' to stop", c.response.message);
  ASSERT_EQ(1u, c.response.cancelled.size());
  EXPECT_EQ("blob", c.response.cancelled[0]);
  EXPECT_EQ(pom::StatusCode::CANCELLED, answer.code) << answer.message;
  EXPECT_EQ(0u, answer.message.rfind(
                    "CANCELLED: reconstruction of 'blob' cancelled by ~cancel_reconstruction "
                    "after ",
                    0))
      << answer.message;
  EXPECT_NE(std::string::npos, answer.message.find("the previous model is kept")) << answer.message;
  EXPECT_LE(seconds, 1.0) << "the issue's bound: a cancelled fill answers within a second";
  // The previous model is kept: the same reconstruction report (count, time, source, quality).
  const pom::GetModelInfo after = call(kNode, "get_model_info", info);
  ASSERT_EQ(1u, after.response.reports.size());
  const auto& a = after.response.reports[0];
  const auto& b = before.response.reports[0];
  EXPECT_EQ(b.particles, a.particles);
  EXPECT_EQ(b.seconds, a.seconds);
  EXPECT_EQ(b.boundary, a.boundary);
  EXPECT_EQ(b.coverage_max, a.coverage_max);
  // The organ is free again: a new cancel finds nothing to stop.
  c.request.organ = "blob";
  c = call(kNode, "cancel_reconstruction", c);
  EXPECT_EQ("no reconstruction of 'blob' is running", c.response.message);
}

TEST(NodeReliability, SigtermDuringAFillExitsWithinTwoSeconds) {
  // A node of its own (this test kills it), started like roslaunch starts one.
  const std::string name = "organ_model_sigterm";
  const std::string log_path = "/tmp/pom_sigterm_" + std::to_string(getpid()) + ".log";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string config = std::string("_patient_config:=") + POM_CORPUS_CONFIG;
    if (freopen(log_path.c_str(), "w", stdout) == nullptr) _exit(127);
    if (dup2(fileno(stdout), STDERR_FILENO) < 0) _exit(127);
    execl(POM_NODE_BINARY, POM_NODE_BINARY, ("__name:=" + name).c_str(), config.c_str(),
          "_publish_rate:=10.0", static_cast<char*>(nullptr));
    _exit(127);
  }
  auto log = [&] {
    std::ifstream in(log_path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  ros::NodeHandle nh;
  Latest<pom::OrganStateArray> state(nh, "/" + name + "/state");
  ASSERT_TRUE(ros::service::waitForService("/" + name + "/reconstruct", ros::Duration(60.0)))
      << log();
  std::thread fill([&] {
    pom::Reconstruct r;
    r.request.organ = "blob";
    r.request.precision = 0.00045;
    ros::service::call("/" + name + "/reconstruct", r);  // fails when the node goes away
  });
  fill.detach();  // its connection ends with the node; nothing of it is used
  ASSERT_TRUE(waitUntilReconstructing(state, "blob", 60.0)) << log();
  ASSERT_EQ(0, kill(pid, SIGTERM));
  const ros::WallTime sent = ros::WallTime::now();
  int status = 0;
  pid_t done = 0;
  while ((done = waitpid(pid, &status, WNOHANG)) == 0 &&
         (ros::WallTime::now() - sent).toSec() < 20.0) {
    ros::WallDuration(0.01).sleep();
  }
  const double seconds = (ros::WallTime::now() - sent).toSec();
  if (done == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    FAIL() << "the node did not exit within 20 s of SIGTERM\n" << log();
  }
  std::cout << "node exited " << seconds << " s after SIGTERM\n";
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status) << "\n" << log();
  EXPECT_EQ(0, WEXITSTATUS(status)) << log();
  // The bound is the 2 s for the node as shipped; an instrumented node (./scripts/test
  // --sanitize or --tsan sets POM_SANITIZER_SLOWDOWN) runs every instruction several times
  // slower, its exit included, and gets the bound times that factor.
  const char* slowdown = std::getenv("POM_SANITIZER_SLOWDOWN");
  const double factor = slowdown ? std::max(1.0, std::atof(slowdown)) : 1.0;
  EXPECT_LE(seconds, 2.0 * factor)
      << "the issue's bound: SIGTERM during a fill exits within 2 s (x " << factor
      << " for a sanitizer build)\n"
      << log();
  std::remove(log_path.c_str());
}

TEST(NodeReliability, OrganInsideAnotherIsRefusedNamingTheOverlap) {
  const std::size_t before = blobParticles(kNode);
  // blob reconstructed exactly where kidney is (same centre and size): their particles overlap
  // by up to a particle diameter; moving each by at most 2 radii cannot free it.
  pom::Reconstruct inside;
  inside.request.mesh = node_probe::icosphere(0.015, Eigen::Vector3d(0.1, 0, 0.25), 3);
  inside.request.units = "m";
  const ros::WallTime t0 = ros::WallTime::now();
  const auto res = reconstruct(kNode, inside);
  std::cout << "refused in " << (ros::WallTime::now() - t0).toSec() << " s: " << res.message
            << "\n";
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, res.code) << res.message;
  EXPECT_EQ(kInsideKidney, res.message);
  EXPECT_EQ(before, blobParticles(kNode));
}

TEST(NodeReliability, BoundaryPressedIntoAnObstacleIsRelaxedAndTimeGoesOn) {
  ros::NodeHandle nh;
  Latest<pom::OrganStateArray> state(nh, kNode + "/state");
  Latest<sensor_msgs::PointCloud2> cloud(nh, kNode + "/particles");
  // blob's sphere (r = 2 cm) with its centre 1.5 cm above the plate (the plane z = -0.2 m):
  // its lowest particles lie within the plate's contact distance by more than half a radius.
  pom::Reconstruct pressed;
  pressed.request.mesh = node_probe::icosphere(0.02, Eigen::Vector3d(0, 0, -0.185), 3);
  pressed.request.units = "m";
  const auto res = reconstruct(kNode, pressed);
  ASSERT_EQ(pom::StatusCode::OK, res.code) << res.message;
  std::cout << res.message << "\n";
  EXPECT_NE(std::string::npos, res.message.find("relaxed against obstacle 'plate' ("))
      << res.message;
  auto a = state.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(a);
  auto c = cloud.waitFor(a->header.stamp, 30.0);
  ASSERT_TRUE(c);
  std::size_t blob = 0;
  sensor_msgs::PointCloud2ConstIterator<float> z(*c, "z"), radius(*c, "radius");
  sensor_msgs::PointCloud2ConstIterator<std::int32_t> organ(*c, "organ");
  for (std::size_t i = 0; i < c->width; ++i, ++z, ++radius, ++organ) {
    if (*organ != 0) continue;
    ++blob;
    EXPECT_GT(*z, -0.2f) << "a particle centre inside the plate";
    EXPECT_GE(*z + 0.2f, 0.5f * *radius - 1e-6f) << "a particle deeper than half its radius";
  }
  EXPECT_GT(blob, 0u);
  auto b = state.waitFor(a->header.stamp, 30.0,
                         [&](const pom::OrganStateArray& s) { return s.sim_time > a->sim_time; });
  ASSERT_TRUE(b) << "the simulated time stopped at " << a->sim_time << " s";
}

TEST(NodeReliability, OrganInsideAnotherIsRolledBackAndTimeGoesOn) {
  // Without the overlap check (~new_organ_overlap_check false), the same model is taken; the
  // World refuses its steps and the node recovers by itself.
  ros::NodeHandle nh;
  const std::string node = kUnchecked;
  Latest<pom::OrganStateArray> state(nh, node + "/state");
  Latest<diagnostic_msgs::DiagnosticArray> diagnostics(nh, "/diagnostics");
  Latest<rosgraph_msgs::Log> log(nh, "/rosout");
  auto s0 = state.waitFor(ros::Time(0), 60.0);
  ASSERT_TRUE(s0);
  const std::size_t before = blobParticles(node);
  // blob reconstructed exactly where kidney is (same centre and size): their particles overlap.
  pom::Reconstruct inside;
  inside.request.mesh = node_probe::icosphere(0.015, Eigen::Vector3d(0.1, 0, 0.25), 3);
  inside.request.units = "m";
  const auto res = reconstruct(node, inside);
  ASSERT_EQ(pom::StatusCode::OK, res.code) << res.message;
  // The World refuses its steps, then recovers: blob rolled back, reported on /diagnostics as
  // ERROR and in the log, and the simulated time goes on.
  const auto error = diagnostics.waitFor(ros::Time(0), 60.0, [](const auto& d) {
    for (const auto& s : d.status) {
      if (s.level == diagnostic_msgs::DiagnosticStatus::ERROR &&
          s.message.find("POM_WORLD_RECOVERED") != std::string::npos) {
        return true;
      }
    }
    return false;
  });
  ASSERT_TRUE(error) << "no ERROR with POM_WORLD_RECOVERED on /diagnostics";
  std::string message;
  for (const auto& s : error->status) {
    if (s.level == diagnostic_msgs::DiagnosticStatus::ERROR) message = s.message;
  }
  std::cout << message << "\n";
  EXPECT_NE(std::string::npos, message.find("10 steps refused in a row")) << message;
  EXPECT_NE(std::string::npos, message.find("organ 'blob' rolled back to its previous model"))
      << message;
  EXPECT_TRUE(log.waitFor(ros::Time(0), 10.0, [](const rosgraph_msgs::Log& l) {
    return l.level == rosgraph_msgs::Log::ERROR && l.msg.rfind("POM_WORLD_RECOVERED: ", 0) == 0;
  })) << "no POM_WORLD_RECOVERED log line";
  EXPECT_EQ(before, blobParticles(node));
  auto a = state.waitFor(error->header.stamp, 30.0);
  ASSERT_TRUE(a);
  auto b = state.waitFor(a->header.stamp, 30.0,
                         [&](const pom::OrganStateArray& s) { return s.sim_time > a->sim_time; });
  ASSERT_TRUE(b) << "the simulated time stopped at " << a->sim_time << " s";
  auto c = state.waitFor(b->header.stamp, 30.0,
                         [&](const pom::OrganStateArray& s) { return s.sim_time > b->sim_time; });
  ASSERT_TRUE(c) << "the simulated time stopped at " << b->sim_time << " s";
}

/// A service of this test process for node_probe::call: its answer to request number `lost`
/// (from 1; 0: none) never leaves it, since the callback shuts the server down (dropping the
/// caller's connection) and advertises it again before returning; with `error_answers`, every
/// request is answered with an error (the callback returns false).
template <typename S>
class FlakyServer {
 public:
  FlakyServer(const std::string& name, int lost, bool error_answers = false)
      : name_(name), lost_(lost), error_answers_(error_answers) {
    std::lock_guard<std::mutex> lock(mutex_);
    server_ = nh_.advertiseService(name_, &FlakyServer::serve, this);
  }
  ~FlakyServer() {
    std::lock_guard<std::mutex> lock(mutex_);
    server_.shutdown();
  }
  FlakyServer(const FlakyServer&) = delete;
  FlakyServer& operator=(const FlakyServer&) = delete;

  /// Requests the callback has run.
  int runs() const { return runs_; }

 private:
  bool serve(typename S::Request&, typename S::Response& res) {
    const int run = ++runs_;
    res.message = "answer of request " + std::to_string(run);
    if (error_answers_) return false;
    if (run == lost_) {
      std::lock_guard<std::mutex> lock(mutex_);
      server_.shutdown();
      server_ = nh_.advertiseService(name_, &FlakyServer::serve, this);
    }
    return true;
  }

  ros::NodeHandle nh_;
  const std::string name_;
  const int lost_;
  const bool error_answers_;
  std::atomic<int> runs_{0};
  std::mutex mutex_;
  ros::ServiceServer server_;
};

/// Runs f, returning the messages of the gtest failures it reports (on this thread) instead of
/// failing the test.
template <typename F>
std::vector<std::string> failuresOf(F&& f) {
  testing::TestPartResultArray results;
  {
    testing::ScopedFakeTestPartResultReporter reporter(
        testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
    f();
  }
  std::vector<std::string> out;
  for (int i = 0; i < results.size(); ++i) out.push_back(results.GetTestPartResult(i).message());
  return out;
}

TEST(NodeProbeCall, AReadOnlyCallLostOnItsConnectionIsSentOnceMore) {
  FlakyServer<pom::GetModelInfo> server("/probe_lost/get_model_info", 1);
  pom::GetModelInfo info;
  const auto failures =
      failuresOf([&] { info = call<pom::GetModelInfo>("/probe_lost", "get_model_info"); });
  EXPECT_TRUE(failures.empty()) << failures.front();
  EXPECT_EQ(2, server.runs());
  EXPECT_EQ("answer of request 2", info.response.message);
  // The next call goes through the retry's connection.
  EXPECT_EQ("answer of request 3",
            call<pom::GetModelInfo>("/probe_lost", "get_model_info").response.message);
}

TEST(NodeProbeCall, AMutatingCallLostOnItsConnectionIsReportedAndNotRepeated) {
  // The first call is answered on a new connection, kept; the answer to the second is lost.
  FlakyServer<pom::Reconstruct> server("/probe_lost/reconstruct", 2);
  EXPECT_EQ("answer of request 1",
            call<pom::Reconstruct>("/probe_lost", "reconstruct").response.message);
  pom::Reconstruct r;
  const auto failures =
      failuresOf([&] { r = call<pom::Reconstruct>("/probe_lost", "reconstruct"); });
  EXPECT_EQ(2, server.runs()) << "a request whose answer was lost must not be sent again";
  EXPECT_EQ("", r.response.message);
  ASSERT_EQ(1u, failures.size());
  EXPECT_NE(std::string::npos,
            failures[0].find("/probe_lost/reconstruct: the connection was lost before the node's "
                             "answer (a connection that had answered before; the node may have "
                             "run the request); not retried: ~reconstruct is not a read-only "
                             "service (node_probe::retrySafe)"))
      << failures[0];
  // The next call makes a new connection.
  EXPECT_EQ("answer of request 3",
            call<pom::Reconstruct>("/probe_lost", "reconstruct").response.message);
}

TEST(NodeProbeCall, AnErrorAnswerIsReportedAndNotRepeated) {
  // Even of a read-only service: the node answered, so the request has run.
  FlakyServer<pom::GetModelInfo> server("/probe_error/get_model_info", 0, true);
  const auto failures =
      failuresOf([&] { call<pom::GetModelInfo>("/probe_error", "get_model_info"); });
  EXPECT_EQ(1, server.runs());
  ASSERT_EQ(1u, failures.size());
  EXPECT_NE(std::string::npos,
            failures[0].find("/probe_error/get_model_info: the node answered with an error "
                             "instead of a response (its service callback returned false or "
                             "threw), or its response did not deserialize; not retried"))
      << failures[0];
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "node_reliability_test");
  ros::AsyncSpinner spinner(4);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}

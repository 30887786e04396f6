// Ten clients and live respiration at once (test/ros/node_load.test).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "node_probe.hpp"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/RespirationSample.h"
#include "particle_organ_model/SetRespiration.h"
#include "particle_organ_model/StatusCode.h"

namespace pom = particle_organ_model;

namespace {

const std::string kNode = "/organ_model";

/// Answer times of one kind of call, and the answers that were not acceptable.
struct Calls {
  std::mutex m;
  std::vector<double> seconds;
  std::vector<std::string> bad;
  void add(double s, bool ok, const std::string& what) {
    std::lock_guard<std::mutex> lock(m);
    seconds.push_back(s);
    if (!ok) bad.push_back(what);
  }
  std::string summary() {
    std::lock_guard<std::mutex> lock(m);
    if (seconds.empty()) return "no call";
    std::vector<double> v = seconds;
    std::sort(v.begin(), v.end());
    std::ostringstream os;
    os << v.size() << " calls, answer median " << 1e3 * v[v.size() / 2] << " ms, p99 "
       << 1e3 * v[std::min(v.size() - 1, v.size() * 99 / 100)] << " ms, max " << 1e3 * v.back()
       << " ms";
    return os.str();
  }
};

TEST(NodeLoad, TenClientsAndLiveRespiration) {
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  double duration = 15.0;
  pnh.getParam("duration", duration);
  ASSERT_TRUE(ros::service::waitForService(kNode + "/get_model_info", ros::Duration(60.0)));

  // ~state: the publish rate and the order of the respiration samples it reflects.
  std::mutex state_mutex;
  std::vector<ros::WallTime> arrivals;
  ros::Time last_stamp;
  std::vector<std::string> order_errors;
  bool measuring = false;
  ros::Subscriber sub = nh.subscribe<pom::OrganStateArray>(
      kNode + "/state", 100, [&](const pom::OrganStateArray::ConstPtr& s) {
        std::lock_guard<std::mutex> lock(state_mutex);
        if (s->respiration_stamp < last_stamp) {
          std::ostringstream os;
          os << "respiration_stamp went back from " << last_stamp << " to " << s->respiration_stamp;
          order_errors.push_back(os.str());
        }
        last_stamp = s->respiration_stamp;
        if (measuring) arrivals.push_back(ros::WallTime::now());
      });
  ros::Publisher samples = nh.advertise<pom::RespirationSample>(kNode + "/respiration_signal", 100);
  while (samples.getNumSubscribers() == 0) ros::WallDuration(0.05).sleep();

  std::atomic<bool> stop{false};
  Calls info_calls, recon_calls, resp_calls;
  const auto timed = [](auto&& f) {
    const ros::WallTime t0 = ros::WallTime::now();
    f();
    return (ros::WallTime::now() - t0).toSec();
  };
  std::vector<std::thread> clients;
  for (int i = 0; i < 5; ++i) {  // five clients asking for the model
    clients.emplace_back([&, i] {
      // Persistent connections, as a client calling at a high rate holds them (a new
      // connection and master lookup per call would test the master and the TCP stack).
      ros::ServiceClient client =
          nh.serviceClient<pom::GetModelInfo>(kNode + "/get_model_info", true);
      while (!stop) {
        pom::GetModelInfo srv;
        srv.request.organ = i % 2 ? "kidney" : "";
        bool reached = false;
        const double s = timed([&] { reached = client.call(srv); });
        info_calls.add(s, reached && srv.response.code == pom::StatusCode::OK,
                       reached ? srv.response.message : "get_model_info did not reach the node");
      }
    });
  }
  for (int i = 0; i < 3; ++i) {  // three reconstructing kidney (lattice: fast); BUSY is fine
    clients.emplace_back([&] {
      ros::ServiceClient client = nh.serviceClient<pom::Reconstruct>(kNode + "/reconstruct", true);
      while (!stop) {
        pom::Reconstruct srv;
        srv.request.organ = "kidney";
        bool reached = false;
        const double s = timed([&] { reached = client.call(srv); });
        recon_calls.add(s,
                        reached && (srv.response.code == pom::StatusCode::OK ||
                                    srv.response.code == pom::StatusCode::BUSY),
                        reached ? srv.response.message : "reconstruct did not reach the node");
        ros::WallDuration(0.05).sleep();
      }
    });
  }
  for (int i = 0; i < 2; ++i) {  // two setting the (same) live driver again and again
    clients.emplace_back([&] {
      ros::ServiceClient client =
          nh.serviceClient<pom::SetRespiration>(kNode + "/set_respiration", true);
      while (!stop) {
        pom::SetRespiration srv;
        srv.request.driver_yaml = "{model: live}";
        bool reached = false;
        const double s = timed([&] { reached = client.call(srv); });
        resp_calls.add(s, reached && srv.response.code == pom::StatusCode::OK,
                       reached ? srv.response.message : "set_respiration did not reach the node");
        ros::WallDuration(0.1).sleep();
      }
    });
  }
  {
    std::lock_guard<std::mutex> lock(state_mutex);
    measuring = true;
  }
  // Live respiration at 25 Hz, a 4 s breathing cycle, increasing stamps.
  const ros::WallTime start = ros::WallTime::now();
  ros::WallRate rate(25.0);
  ros::Time last_sent;
  std::size_t sent = 0;
  while ((ros::WallTime::now() - start).toSec() < duration) {
    pom::RespirationSample m;
    m.header.stamp = ros::Time::now();
    const double t = (ros::WallTime::now() - start).toSec();
    m.amplitude = 0.5 - 0.5 * std::cos(2.0 * M_PI * t / 4.0);
    samples.publish(m);
    last_sent = m.header.stamp;
    ++sent;
    rate.sleep();
  }
  const double elapsed = (ros::WallTime::now() - start).toSec();
  stop = true;
  for (auto& c : clients) c.join();
  {
    std::lock_guard<std::mutex> lock(state_mutex);
    measuring = false;
  }
  // The state catches up with the last sample (nothing is reordered or lost at the end).
  const ros::WallTime wait0 = ros::WallTime::now();
  ros::Time seen;
  while ((ros::WallTime::now() - wait0).toSec() < 10.0) {
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      seen = last_stamp;
    }
    if (seen == last_sent) break;
    ros::WallDuration(0.05).sleep();
  }
  std::size_t published = 0;
  {
    std::lock_guard<std::mutex> lock(state_mutex);
    published = arrivals.size();
    for (const auto& e : order_errors) ADD_FAILURE() << e;
  }
  std::cout << "load for " << elapsed << " s: " << sent << " respiration samples at 25 Hz; "
            << "~state published " << published / elapsed << " Hz (configured 20 Hz)\n"
            << "  get_model_info: " << info_calls.summary() << "\n"
            << "  reconstruct:    " << recon_calls.summary() << "\n"
            << "  set_respiration: " << resp_calls.summary() << "\n";
  EXPECT_EQ(last_sent, seen) << "the last sample sent is not the one the state reflects";
  for (Calls* c : {&info_calls, &recon_calls, &resp_calls}) {
    EXPECT_FALSE(c->seconds.empty());
    for (const auto& b : c->bad) ADD_FAILURE() << b;
  }
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "node_load_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}

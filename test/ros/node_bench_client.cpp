// The measuring side of the node publishing benchmark (test/ros/node_bench.py starts the master,
// the node and this client). It subscribes to ~particles, ~markers, ~surfaces and ~state (and
// deserialises them, as a consumer would) and ~targets, publishes ~respiration_signal samples, and
// prints, over the window: the rate and size of each topic, the node's CPU use (from /proc/<pid>,
// per thread), and the latency from a respiration sample's stamp to the first ~targets and the
// first ~state publication that reflect it, at arrival and in the node (header.stamp). A ~state
// names the sample it reflects (OrganStateArray.respiration_stamp); a ~targets message is of the
// same snapshot as the ~state of the same header.stamp, which gives its sample.
//   node_bench_client --pid PID [--seconds S] [--warmup S] [--sample-rate HZ] [--ns /organ_model]
// Prints figures, asserts nothing.
#include <dirent.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <unistd.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/OrganSurfaceArray.h"
#include "particle_organ_model/RespirationSample.h"
#include "particle_organ_model/TargetArray.h"

namespace {

struct Counter {
  std::atomic<bool>* measuring = nullptr;
  std::mutex m;
  std::size_t count = 0;
  double bytes = 0.0;
  template <typename M>
  void add(const M& msg) {
    if (!*measuring) return;
    std::lock_guard<std::mutex> lock(m);
    ++count;
    bytes += ros::serialization::serializationLength(msg);
  }
};

long ticksOf(const std::string& stat_path) {
  std::ifstream f(stat_path);
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::size_t close = s.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream rest(s.substr(close + 2));
  std::vector<std::string> fields;
  std::string x;
  while (rest >> x) fields.push_back(x);
  if (fields.size() < 13) return 0;
  return std::stol(fields[11]) + std::stol(fields[12]);  // utime + stime
}

std::map<std::string, long> threadTicks(int pid) {
  std::map<std::string, long> out;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* d = opendir(dir.c_str());
  if (!d) return out;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream comm(dir + "/" + e->d_name + "/comm");
    std::string name;
    std::getline(comm, name);
    out[name] += ticksOf(dir + "/" + e->d_name + "/stat");
  }
  closedir(d);
  return out;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t k = static_cast<std::size_t>(std::lround(q / 100.0 * (v.size() - 1)));
  return v[std::min(k, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "node_bench_client", ros::init_options::AnonymousName);
  int pid = 0;
  double seconds = 20.0, warmup = 5.0, sample_rate = 25.0;
  std::string ns = "/organ_model";
  bool surfaces_too = true;  // --surfaces 0: subscribe to ~particles and ~state only
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--pid") pid = std::stoi(argv[i + 1]);
    if (a == "--seconds") seconds = std::stod(argv[i + 1]);
    if (a == "--warmup") warmup = std::stod(argv[i + 1]);
    if (a == "--sample-rate") sample_rate = std::stod(argv[i + 1]);
    if (a == "--ns") ns = argv[i + 1];
    if (a == "--surfaces") surfaces_too = std::stoi(argv[i + 1]) != 0;
  }
  ros::NodeHandle nh;
  std::atomic<bool> measuring{false};
  Counter particles, markers, surfaces, state, targets;
  for (Counter* c : {&particles, &markers, &surfaces, &state, &targets}) c->measuring = &measuring;
  std::mutex lat_mutex;
  std::vector<double> lat_arrival, lat_node, tlat_arrival, tlat_node;
  ros::Time last_stamp, last_target_sample;
  // Joining ~targets to the ~state of the same snapshot (header.stamp), whichever comes first.
  std::map<ros::Time, ros::Time> sample_of;       // state header.stamp -> respiration_stamp
  std::map<ros::Time, ros::Time> target_arrival;  // targets header.stamp -> arrival time
  auto join = [&](const ros::Time& stamp) {       // with lat_mutex held
    const auto s = sample_of.find(stamp);
    const auto t = target_arrival.find(stamp);
    if (s == sample_of.end() || t == target_arrival.end()) return;
    if (measuring && !s->second.isZero() && s->second != last_target_sample) {
      last_target_sample = s->second;
      tlat_arrival.push_back((t->second - s->second).toSec() * 1e3);
      tlat_node.push_back((stamp - s->second).toSec() * 1e3);
    }
    // Older unmatched entries (a message dropped by a queue) are of no use any more.
    sample_of.erase(sample_of.begin(), std::next(s));
    target_arrival.erase(target_arrival.begin(), std::next(t));
  };
  std::atomic<std::size_t> n_particles{0};

  const auto hints = ros::TransportHints().tcpNoDelay();
  auto s1 = nh.subscribe<sensor_msgs::PointCloud2>(
      ns + "/particles", 2, [&](const sensor_msgs::PointCloud2::ConstPtr& m) { particles.add(*m); },
      ros::VoidConstPtr(), hints);
  ros::Subscriber s2, s3;
  if (surfaces_too) {
    s2 = nh.subscribe<visualization_msgs::MarkerArray>(
        ns + "/markers", 2,
        [&](const visualization_msgs::MarkerArray::ConstPtr& m) { markers.add(*m); },
        ros::VoidConstPtr(), hints);
    s3 = nh.subscribe<particle_organ_model::OrganSurfaceArray>(
        ns + "/surfaces", 2,
        [&](const particle_organ_model::OrganSurfaceArray::ConstPtr& m) { surfaces.add(*m); },
        ros::VoidConstPtr(), hints);
  }
  auto s4 = nh.subscribe<particle_organ_model::OrganStateArray>(
      ns + "/state", 20,
      [&](const particle_organ_model::OrganStateArray::ConstPtr& m) {
        const ros::Time now = ros::Time::now();
        std::size_t n = 0;
        for (const auto& o : m->organs) n += o.particles;
        n_particles = n;
        state.add(*m);
        std::lock_guard<std::mutex> lock(lat_mutex);
        sample_of[m->header.stamp] = m->respiration_stamp;
        join(m->header.stamp);
        if (!measuring) return;
        if (!m->respiration_stamp.isZero() && m->respiration_stamp != last_stamp) {
          last_stamp = m->respiration_stamp;
          lat_arrival.push_back((now - m->respiration_stamp).toSec() * 1e3);
          lat_node.push_back((m->header.stamp - m->respiration_stamp).toSec() * 1e3);
        }
      },
      ros::VoidConstPtr(), hints);
  auto s5 = nh.subscribe<particle_organ_model::TargetArray>(
      ns + "/targets", 20,
      [&](const particle_organ_model::TargetArray::ConstPtr& m) {
        const ros::Time now = ros::Time::now();
        targets.add(*m);
        std::lock_guard<std::mutex> lock(lat_mutex);
        target_arrival[m->header.stamp] = now;
        join(m->header.stamp);
      },
      ros::VoidConstPtr(), hints);
  ros::Publisher pub =
      nh.advertise<particle_organ_model::RespirationSample>(ns + "/respiration_signal", 10);
  ros::AsyncSpinner spinner(4);
  spinner.start();

  const ros::WallTime up_deadline = ros::WallTime::now() + ros::WallDuration(600.0);
  while (ros::ok() && n_particles == 0 && ros::WallTime::now() < up_deadline) {
    ros::WallDuration(0.1).sleep();
  }
  std::printf("node up: %zu particles\n", static_cast<std::size_t>(n_particles));

  std::atomic<bool> stop{false};
  std::thread breathe([&] {
    const ros::WallTime t0 = ros::WallTime::now();
    for (long k = 1; !stop && ros::ok(); ++k) {
      particle_organ_model::RespirationSample s;
      s.header.stamp = ros::Time::now();
      const double t = (ros::WallTime::now() - t0).toSec();
      s.amplitude = 0.5 - 0.5 * std::cos(2.0 * M_PI * t / 4.0);
      pub.publish(s);
      const ros::WallTime next = t0 + ros::WallDuration(k / sample_rate);
      const ros::WallDuration wait = next - ros::WallTime::now();
      if (wait > ros::WallDuration(0)) wait.sleep();
    }
  });
  ros::WallDuration(warmup).sleep();
  const long c0 = pid ? ticksOf("/proc/" + std::to_string(pid) + "/stat") : 0;
  const auto th0 = pid ? threadTicks(pid) : std::map<std::string, long>();
  const ros::WallTime w0 = ros::WallTime::now();
  measuring = true;
  ros::WallDuration(seconds).sleep();
  measuring = false;
  const double wall = (ros::WallTime::now() - w0).toSec();
  const long c1 = pid ? ticksOf("/proc/" + std::to_string(pid) + "/stat") : 0;
  const auto th1 = pid ? threadTicks(pid) : std::map<std::string, long>();
  stop = true;
  breathe.join();
  const double hz = static_cast<double>(sysconf(_SC_CLK_TCK));

  std::printf("%zu particles, window %.1f s\n", static_cast<std::size_t>(n_particles), wall);
  const std::pair<const char*, Counter*> topics[] = {{"particles", &particles},
                                                     {"markers", &markers},
                                                     {"surfaces", &surfaces},
                                                     {"state", &state},
                                                     {"targets", &targets}};
  for (const auto& [name, c] : topics) {
    std::printf("  %-10s %6.1f Hz  %7.2f MB/msg  %7.1f MB/s\n", name, c->count / wall,
                c->count ? c->bytes / c->count / 1e6 : 0.0, c->bytes / 1e6 / wall);
  }
  if (pid) {
    std::printf("  node CPU %6.1f %% of one core in all\n", 100.0 * (c1 - c0) / hz / wall);
    for (const auto& [name, t] : th1) {
      const long d = t - (th0.count(name) ? th0.at(name) : 0);
      if (d > 0) std::printf("    thread %-16s %6.1f %%\n", name.c_str(), 100.0 * d / hz / wall);
    }
  }
  std::printf("  respiration sample -> ~targets reflecting it (%zu samples):\n",
              tlat_arrival.size());
  std::printf("    at arrival: median %.1f ms, p99 %.1f ms\n", percentile(tlat_arrival, 50),
              percentile(tlat_arrival, 99));
  std::printf("    in the node (header.stamp): median %.1f ms, p99 %.1f ms\n",
              percentile(tlat_node, 50), percentile(tlat_node, 99));
  std::printf("  respiration sample -> ~state reflecting it (%zu samples):\n", lat_arrival.size());
  std::printf("    at arrival: median %.1f ms, p99 %.1f ms\n", percentile(lat_arrival, 50),
              percentile(lat_arrival, 99));
  std::printf("    in the node (header.stamp): median %.1f ms, p99 %.1f ms\n",
              percentile(lat_node, 50), percentile(lat_node, 99));
  spinner.stop();
  return 0;
}

#include "particle_organ_model/ros/organ_model_node.hpp"

#include <pthread.h>
#include <tf2_eigen/tf2_eigen.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>

#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/OrganSurfaceArray.h"
#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/core/planning/envelope.hpp"
#include "particle_organ_model/ros/constants.hpp"
#include "particle_organ_model/ros/markers.hpp"
#include "particle_organ_model/ros/msg_conversion.hpp"
#include "particle_organ_model/ros/path_security.hpp"

namespace particle_organ_model_ros {
namespace {

using Clock = std::chrono::steady_clock;

// rosconsole's ROS_*_THROTTLE macros keep the time of their last message in a plain static that
// every calling thread reads and writes: a data race (ThreadSanitizer reported it when two service
// threads refused requests at once). POM_THROTTLED keeps it in an atomic, one per call site, and
// lets a statement through at most once per `period` seconds of ROS time (again when time goes
// backwards, as rosconsole does).
class Throttle {
 public:
  bool pass(double period) {
    const double now = ros::Time::now().toSec();
    double last = last_.load(std::memory_order_relaxed);
    while (now - last >= period || now < last) {
      if (last_.compare_exchange_weak(last, now, std::memory_order_relaxed)) return true;
    }
    return false;
  }

 private:
  std::atomic<double> last_{-std::numeric_limits<double>::infinity()};
};
#define POM_THROTTLED(period, statement)      \
  do {                                        \
    static Throttle pom_throttle;             \
    if (pom_throttle.pass(period)) statement; \
  } while (false)

std::string directoryOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Runs a service body; every failure becomes {code, message} and a throttled,
// searchable log line "POM_<WHAT>_FAILED: <CODE>: <message>".
template <typename Response, typename Body>
bool answer(const char* what, Response& res, Body&& body) {
  try {
    body();
    res.code = msgs::StatusCode::OK;
    if (res.message.empty()) res.message = "ok";
  } catch (const core::Error& e) {
    res.code = toStatusCode(e.code());
    res.message = std::string(core::errorCodeName(e.code())) + ": " + e.what();
    POM_THROTTLED(1.0, ROS_WARN_STREAM("POM_" << what << "_FAILED: " << res.message));
  } catch (const std::exception& e) {
    res.code = msgs::StatusCode::INTERNAL;
    res.message = std::string("INTERNAL: ") + e.what();
    POM_THROTTLED(1.0, ROS_ERROR_STREAM("POM_" << what << "_FAILED: " << res.message));
  }
  return true;  // the answer carries the outcome; the call itself succeeded
}

// The same for topic callbacks (nothing to answer).
template <typename Body>
void guard(const char* what, Body&& body) {
  try {
    body();
  } catch (const core::Error& e) {
    POM_THROTTLED(
        1.0, ROS_WARN_STREAM("POM_" << what << "_REFUSED: " << core::errorCodeName(e.code()) << ": "
                                    << e.what()));
  } catch (const std::exception& e) {
    POM_THROTTLED(1.0, ROS_ERROR_STREAM("POM_" << what << "_REFUSED: INTERNAL: " << e.what()));
  }
}

// The World lock as taken by callbacks: announced, so that the simulation thread lets it through.
class CallbackLock {
 public:
  CallbackLock(std::mutex& m, std::atomic<int>& waiters) : waiters_(waiters) {
    ++waiters_;
    lock_ = std::unique_lock<std::mutex>(m);
    --waiters_;
  }

 private:
  std::atomic<int>& waiters_;
  std::unique_lock<std::mutex> lock_;
};

// RAII: marks an organ busy for the time of a reconstruction.
class BusyGuard {
 public:
  BusyGuard(std::mutex& m, std::set<std::string>& busy, std::set<std::string>& cancelled,
            const std::string& organ, const std::uint64_t& generation)
      : m_(m), busy_(busy), cancelled_(cancelled), organ_(organ) {
    std::lock_guard<std::mutex> lock(m_);
    if (!busy_.insert(organ_).second) {
      throw core::Error(core::ErrorCode::kBusy,
                        "organ '" + organ_ + "' is already being reconstructed");
    }
    generation_ = generation;
  }
  /// The release generation when the organ was marked busy (test hook).
  std::uint64_t generation() const { return generation_; }
  ~BusyGuard() {
    std::lock_guard<std::mutex> lock(m_);
    busy_.erase(organ_);
    cancelled_.erase(organ_);  // a cancel applies to the reconstruction running when it came
  }
  BusyGuard(const BusyGuard&) = delete;
  BusyGuard& operator=(const BusyGuard&) = delete;

 private:
  std::mutex& m_;
  std::set<std::string>& busy_;
  std::set<std::string>& cancelled_;
  std::string organ_;
  std::uint64_t generation_ = 0;
};

void checkMeshSize(const shape_msgs::Mesh& mesh, const NodeOptions& o) {
  if (static_cast<std::int64_t>(mesh.vertices.size()) > o.max_request_vertices ||
      static_cast<std::int64_t>(mesh.triangles.size()) > o.max_request_triangles) {
    throw core::LimitExceeded("mesh of " + std::to_string(mesh.vertices.size()) + " vertices and " +
                              std::to_string(mesh.triangles.size()) +
                              " triangles exceeds the limits (max_request_vertices " +
                              std::to_string(o.max_request_vertices) + ", max_request_triangles " +
                              std::to_string(o.max_request_triangles) + ")");
  }
}

}  // namespace

OrganModelNode::OrganModelNode(const ::ros::NodeHandle& nh, const ::ros::NodeHandle& pnh)
    : options_(readNodeOptions(pnh)),
      scene_(core::loadScene(options_.patient_config)),
      scene_dir_(directoryOf(options_.patient_config)),
      nh_(nh),
      pnh_(pnh),
      updater_(nh, pnh) {
  if (options_.dt > 0.0) scene_.integrator.dt = options_.dt;
  scene_.validate();

  ROS_INFO_STREAM("POM_START: patient config " << options_.patient_config << ": "
                                               << scene_.organs.size() << " organs, "
                                               << scene_.obstacles.size() << " obstacles");
  auto last_log = std::make_shared<Clock::time_point>(Clock::now() - std::chrono::seconds(10));
  core::World::Progress progress = [last_log](const std::string& organ, double fraction,
                                              const std::string& text) {
    if (Clock::now() - *last_log < std::chrono::milliseconds(500) && fraction < 1.0) return;
    *last_log = Clock::now();
    ROS_INFO("POM_PROGRESS: %s %3.0f%% %s", organ.c_str(), 100.0 * fraction, text.c_str());
  };
  world_ = std::make_unique<core::World>(scene_, options_.reconstruct_on_start, progress);
  world_->setRespirationRateLimit(options_.max_respiration_rate);
  world_->setPlacementOptions(options_.placement());
  // Targets bind now when the organs have particles (a bad target config stops the start).
  if (!scene_.targets.empty() && options_.reconstruct_on_start)
    targets_ = std::make_unique<core::TargetTracker>(*world_);
  for (const auto& [obstacle, frame] : options_.follow_tf) {
    bool found = false;
    for (const auto& o : scene_.obstacles) found = found || o.name == obstacle;
    if (!found) {
      throw core::ConfigError("parameter 'follow_tf/" + obstacle +
                              "': no obstacle of that name in " + options_.patient_config);
    }
  }
  paused_ = options_.start_paused;

  if (options_.publish_tf) {
    static_broadcaster_.sendTransform(
        toTransformStamped(isometryFromXyzRpy(options_.patient_pose), options_.world_frame,
                           options_.patient_frame, ::ros::Time::now()));
  }
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);

  ::ros::NodeHandle& p = pnh_;
  particles_pub_ = p.advertise<sensor_msgs::PointCloud2>(kParticlesTopic, 1);
  markers_pub_ = p.advertise<visualization_msgs::MarkerArray>(kMarkersTopic, 1);
  surfaces_pub_ = p.advertise<msgs::OrganSurfaceArray>(kSurfacesTopic, 1);
  state_pub_ = p.advertise<msgs::OrganStateArray>(kStateTopic, 10);
  {
    core::PredictionOptions prediction;
    prediction.horizon = options_.prediction_horizon;
    prediction_ = std::make_unique<TargetPrediction>(prediction);
  }
  report_pub_ = p.advertise<msgs::ReconstructionReport>(kReconstructionTopic, 16, /*latch=*/true);
  targets_pub_ = p.advertise<msgs::TargetArray>(kTargetsTopic, 10);
  targets_predicted_pub_ = p.advertise<msgs::TargetArray>(kTargetsPredictedTopic, 10);

  respiration_sub_ = p.subscribe(kRespirationTopic, 100, &OrganModelNode::respirationCallback, this,
                                 ::ros::TransportHints().tcpNoDelay());
  obstacle_poses_sub_ =
      p.subscribe(kObstaclePosesTopic, 10, &OrganModelNode::obstaclePosesCallback, this);
  boundary_mesh_sub_ =
      p.subscribe(kBoundaryMeshTopic, 2, &OrganModelNode::boundaryMeshCallback, this);

  services_.push_back(
      p.advertiseService(kReconstructService, &OrganModelNode::reconstructService, this));
  services_.push_back(p.advertiseService(kSetObstacleMotionService,
                                         &OrganModelNode::setObstacleMotionService, this));
  services_.push_back(
      p.advertiseService(kSetRespirationService, &OrganModelNode::setRespirationService, this));
  services_.push_back(
      p.advertiseService(kAddParticlesService, &OrganModelNode::addParticlesService, this));
  services_.push_back(
      p.advertiseService(kRemoveParticlesService, &OrganModelNode::removeParticlesService, this));
  services_.push_back(p.advertiseService(kResetService, &OrganModelNode::resetService, this));
  services_.push_back(
      p.advertiseService(kGetModelInfoService, &OrganModelNode::getModelInfoService, this));
  services_.push_back(
      p.advertiseService(kSaveModelService, &OrganModelNode::saveModelService, this));
  services_.push_back(
      p.advertiseService(kLoadModelService, &OrganModelNode::loadModelService, this));
  services_.push_back(p.advertiseService(kPauseService, &OrganModelNode::pauseService, this));
  services_.push_back(p.advertiseService(kResumeService, &OrganModelNode::resumeService, this));
  services_.push_back(p.advertiseService(kCancelReconstructionService,
                                         &OrganModelNode::cancelReconstructionService, this));
  services_.push_back(p.advertiseService(kComputeMotionEnvelopeService,
                                         &OrganModelNode::computeMotionEnvelopeService, this));
  if (options_.test_hold_reconstructions) {
    ROS_WARN(
        "POM_TEST_HOOK: ~test_hold_reconstructions is set: every reconstruction waits for "
        "~test/release_reconstructions (tests only)");
    services_.push_back(p.advertiseService("test/release_reconstructions",
                                           &OrganModelNode::releaseReconstructionsService, this));
  }

  updater_.setHardwareID("particle_organ_model");
  updater_.add("simulation", this, &OrganModelNode::diagnose);
  diag_wall_ = Clock::now();

  // Reports of the organs reconstructed at start, latched.
  {
    CallbackLock lock(world_mutex_, lock_waiters_);
    for (const auto& name : world_->organNames()) {
      try {
        report_pub_.publish(toMessage(world_->organReconstruction(name).report, name,
                                      world_->organReconstruction(name).source));
      } catch (const core::Error&) {
        // An organ without a model yet (reconstruct_on_start false) has no
        // report.
      }
    }
  }

  sim_thread_ = std::thread(&OrganModelNode::simulationLoop, this);
  // The publish timer has a queue and a thread of its own: a long publication (a big model) must
  // not keep the spinner threads of the services busy-retrying it (roscpp requeues a timer that
  // is still running), nor wait behind a long ~reconstruct.
  ::ros::NodeHandle publish_nh(nh_);
  publish_nh.setCallbackQueue(&publish_queue_);
  publish_timer_ = publish_nh.createTimer(::ros::Duration(1.0 / options_.publish_rate),
                                          &OrganModelNode::publishTimer, this);
  publish_thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pom_publish");
    while (!stop_ && ::ros::ok()) publish_queue_.callAvailable(::ros::WallDuration(0.1));
  });
  if (!options_.follow_tf.empty()) {
    follow_tf_timer_ = nh_.createTimer(::ros::Duration(1.0 / options_.publish_rate),
                                       &OrganModelNode::followTfTimer, this);
  }
  diagnostics_timer_ = nh_.createTimer(::ros::Duration(options_.diagnostic_period),
                                       &OrganModelNode::diagnosticsTimer, this);
  ROS_INFO("POM_READY: publishing in frame '%s' at %.1f Hz, dt %.3g s, %s",
           options_.patient_frame.c_str(), options_.publish_rate, scene_.integrator.dt,
           options_.real_time ? "real-time pacing" : "as fast as possible");
}

void OrganModelNode::requestStop() {
  stop_ = true;
  sim_wait_.notify_all();
  released_.notify_all();
}

OrganModelNode::~OrganModelNode() {
  publish_timer_.stop();
  follow_tf_timer_.stop();
  diagnostics_timer_.stop();
  requestStop();
  if (sim_thread_.joinable()) sim_thread_.join();
  if (publish_thread_.joinable()) publish_thread_.join();
}

// ---------------------------------------------------------------------------------------------
// Simulation thread.

void OrganModelNode::simulationLoop() {
  pthread_setname_np(pthread_self(), "pom_sim");  // visible in top -H and in node_bench.py
  const double dt = scene_.integrator.dt;
  Clock::time_point base_wall = Clock::now();
  double base_sim = 0.0;
  while (!stop_) {
    if (paused_) {
      std::unique_lock<std::mutex> lock(sim_wait_mutex_);
      sim_wait_.wait_for(lock, std::chrono::milliseconds(20));
      rebase_ = true;
      continue;
    }
    double sim_now = 0.0;
    {
      std::lock_guard<std::mutex> lock(world_mutex_);
      sim_now = world_->time();
    }
    if (rebase_.exchange(false)) {
      base_wall = Clock::now();
      base_sim = sim_now;
    }
    int due = 64;  // as fast as possible: steps per lock
    if (options_.real_time) {
      const double wall = std::chrono::duration<double>(Clock::now() - base_wall).count();
      const double target = base_sim + wall * options_.time_scale;
      const double behind = target - sim_now;
      if (behind < dt) {
        // Ahead of real time: sleep until the next step is due (at least 1 ms,
        // so that a small dt does not turn into a busy loop; the steps then
        // come in bursts).
        const double wait = std::max(1e-3, (dt - behind) / options_.time_scale);
        std::unique_lock<std::mutex> lock(sim_wait_mutex_);
        sim_wait_.wait_for(lock, std::chrono::duration<double>(std::min(wait, 0.05)));
        continue;
      }
      if (behind > 0.5 * options_.time_scale) {
        // More than half a second behind: the machine cannot keep up; drop the
        // backlog.
        ++late_;
        POM_THROTTLED(5.0, ROS_WARN("POM_SIM_BEHIND: the simulation cannot keep real "
                                    "time (%.2f s behind); "
                                    "real-time factor below %.2f",
                                    behind, options_.time_scale));
        rebase_ = true;
      }
      due = static_cast<int>(std::min(behind / dt, 64.0));
      due = std::max(due, 1);
    }
    for (int k = 0; k < due && !stop_ && !paused_; ++k) {
      core::StepReport report;
      {
        std::lock_guard<std::mutex> lock(world_mutex_);
        if (paused_) break;  // checked under the lock: ~pause answers after the last step
        applyPendingInputs();
        try {
          report = world_->step();
        } catch (const std::exception& e) {
          // The World refuses bad steps itself; anything thrown is a refusal too, never the end
          // of the simulation thread (an uncaught exception would terminate the node).
          report.ok = false;
          report.refused_steps = 1;
          report.message = std::string("step failed: ") + e.what();
        }
        // The sample's amplitude is reflected once a rate-limited approach has reached it.
        if (world_->respirationInputSettled()) applied_respiration_stamp_ = fed_respiration_stamp_;
        // The organ replaced last stays the first suspect of a frozen World until it has
        // stepped for a while.
        if (report.ok && previous_model_ && ++steps_since_replace_ >= kSuspectSteps) {
          previous_model_.reset();
          last_replaced_organ_.clear();
        }
      }
      // A callback waiting for the World goes first (std::mutex is not fair: re-locking at once
      // would starve the publisher and the services while the simulation runs behind).
      while (lock_waiters_.load() > 0 && !stop_) std::this_thread::yield();
      ++steps_;
      substeps_ += static_cast<std::uint64_t>(std::max(report.substeps, 1));
      if (report.ok) refused_in_a_row_ = 0;
      if (report.refused_steps > 0 || !report.ok) {
        refused_steps_ += static_cast<std::uint64_t>(std::max(report.refused_steps, 1));
        {
          std::lock_guard<std::mutex> lock(metrics_mutex_);
          last_step_message_ = report.message;
        }
        POM_THROTTLED(1.0, ROS_WARN("POM_STEP_REFUSED: %s", report.message.c_str()));
        if (!report.ok && options_.recover_after_refused_steps > 0 &&
            ++refused_in_a_row_ >= options_.recover_after_refused_steps) {
          // The World would stay frozen (every retry refused the same way, e.g. an organ
          // reconstructed inside another one): recovered here, and the simulation goes on.
          refused_in_a_row_ = 0;
          std::string done;
          {
            std::lock_guard<std::mutex> lock(world_mutex_);
            done = recoverWorld(report.message);
          }
          std::lock_guard<std::mutex> lock(metrics_mutex_);
          last_recovery_ = done;
          last_recovery_at_ = Clock::now();
          ++recoveries_;
        }
        if (!report.ok) {
          // The same step would be retried at once (a refusal costs several sub-steps under the
          // World lock): give the publisher and the services the World first, and let new inputs
          // (a smoother respiration sample) arrive.
          std::unique_lock<std::mutex> lock(sim_wait_mutex_);
          sim_wait_.wait_for(lock, std::chrono::milliseconds(20));
          rebase_ = true;
          break;
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Publishing.

OrganModelNode::Snapshot OrganModelNode::takeSnapshot() {
  Snapshot s;
  s.cloud_out = options_.publish_particles && particles_pub_.getNumSubscribers() > 0;
  s.surfaces_out = surfaces_pub_.getNumSubscribers() > 0;
  s.markers_out = options_.publish_markers && markers_pub_.getNumSubscribers() > 0;
  const bool want_particles = s.cloud_out || (s.markers_out && options_.markers.particles);
  const bool want_surfaces = s.surfaces_out || s.markers_out;
  const bool want_obstacles = s.markers_out;
  {
    std::lock_guard<std::mutex> busy(busy_mutex_);
    s.reconstructing.assign(busy_organs_.begin(), busy_organs_.end());
  }
  CallbackLock lock(world_mutex_, lock_waiters_);
  s.stamp = ::ros::Time::now();
  s.sim_time = world_->time();
  s.amplitude = world_->respirationAmplitude();
  s.phase = world_->respirationPhase();
  s.paused = paused_;
  s.respiration_stamp = applied_respiration_stamp_;
  s.organ_names = world_->organNames();
  if (want_particles) s.particles = world_->particles();
  if (want_surfaces) s.surfaces = world_->surfaces();
  if (want_obstacles) s.obstacles = world_->obstacles();
  if (want_obstacles) {
    for (const auto& name : s.organ_names) {
      s.layer_names.emplace_back();
      try {
        for (const auto& l : world_->organReconstruction(name).layers) {
          s.layer_names.back().push_back(l.name);
        }
      } catch (const core::Error&) {
        // No model yet: colours by index.
      }
    }
  }
  s.metrics = world_->metrics();
  // Empty arrays without configured targets: every advertised topic carries messages.
  s.targets_out =
      targets_pub_.getNumSubscribers() > 0 || targets_predicted_pub_.getNumSubscribers() > 0;
  const bool targets_drawn = s.markers_out && options_.markers.targets;
  if ((s.targets_out || targets_drawn) && !scene_.targets.empty()) s.targets = targetStates();
  return s;
}

std::vector<core::TargetState> OrganModelNode::targetStates() {
  if (!targets_) {
    try {
      targets_ = std::make_unique<core::TargetTracker>(*world_);
    } catch (const core::Error& e) {
      POM_THROTTLED(5.0, ROS_WARN_STREAM("POM_TARGETS_UNBOUND: " << core::errorCodeName(e.code())
                                                                 << ": " << e.what()));
      return {};
    }
  }
  targets_->sync(*world_);
  return targets_->states(*world_, true);
}

void OrganModelNode::publishTimer(const ::ros::TimerEvent&) {
  guard("PUBLISH", [&] {
    const Snapshot s = takeSnapshot();
    std_msgs::Header header;
    header.stamp = s.stamp;
    header.frame_id = options_.patient_frame;
    // Build every message first: a NaN anywhere throws and nothing of this
    // frame is published.
    msgs::OrganStateArray state =
        toMessage(s.metrics, header, s.sim_time, s.amplitude, s.phase, s.paused);
    state.respiration_stamp = s.respiration_stamp;
    state.reconstructing = s.reconstructing;
    sensor_msgs::PointCloud2 cloud;
    const bool cloud_out = s.cloud_out;
    if (cloud_out) cloud = toPointCloud(s.particles, header);
    msgs::OrganSurfaceArray surfaces;
    const bool surfaces_out = s.surfaces_out;
    if (surfaces_out) surfaces = toMessage(s.surfaces, s.metrics, header, s.sim_time);
    visualization_msgs::MarkerArray markers;
    const bool markers_out = s.markers_out;
    if (markers_out) {
      bool reset = false;
      {
        CallbackLock lock(world_mutex_, lock_waiters_);
        reset = markers_need_reset_;
        markers_need_reset_ = false;
      }
      MarkerInput in;
      in.organ_names = s.organ_names;
      in.layer_names = s.layer_names;
      for (const auto& organ : scene_.organs) {  // the scene's display settings (fixed)
        in.surface_colors.push_back(organ.surface.color);
        in.surface_alphas.push_back(organ.surface.alpha);
        in.particle_markers.push_back(organ.surface.particle_markers);
      }
      in.particles = &s.particles;
      in.surfaces = &s.surfaces;
      in.obstacles = &s.obstacles;
      in.metrics = &s.metrics;
      in.targets = &s.targets;
      markers = buildMarkers(in, header, options_.markers, reset, &marker_meshes_);
      for (const DisplayMeshBuild& b : marker_meshes_.takeBuilds()) {
        ROS_INFO_STREAM("POM_MARKER_MESH: ~markers draws "
                        << b.key << " with " << b.triangles_out << " of its " << b.triangles_in
                        << " triangles (cell " << 1e3 * b.cell << " mm; clustered in "
                        << 1e3 * b.seconds << " ms)");
      }
    }
    double drift = 0.0;
    for (const auto& m : s.metrics) {
      if (m.rest_volume > 0.0) drift = std::max(drift, std::abs(m.volume_ratio - 1.0));
    }
    {
      std::lock_guard<std::mutex> lock(metrics_mutex_);
      max_volume_drift_ = drift;
    }
    // Targets: a non-finite one is left out of this frame (the others are published).
    msgs::TargetArray targets;
    targets.header = header;
    targets.horizon = 0.0;
    for (const auto& t : s.targets) {
      try {
        targets.targets.push_back(toMessage(t, s.stamp));
      } catch (const core::Error& e) {
        ++skipped_targets_;
        {
          std::lock_guard<std::mutex> lock(metrics_mutex_);
          last_skipped_target_ = t.name;
        }
        POM_THROTTLED(1.0, ROS_WARN_STREAM("POM_TARGET_SKIPPED: " << e.what()));
      }
    }
    state_pub_.publish(state);
    if (s.targets_out) {
      targets_pub_.publish(targets);
      publishPredictedTargets(targets);  // the same targets ~prediction_horizon ahead
    }
    if (cloud_out) particles_pub_.publish(cloud);
    if (surfaces_out) surfaces_pub_.publish(surfaces);
    if (markers_out) markers_pub_.publish(markers);
  });
}

void OrganModelNode::followTfTimer(const ::ros::TimerEvent&) {
  for (const auto& [obstacle, frame] : options_.follow_tf) {
    guard("FOLLOW_TF", [&] {
      geometry_msgs::TransformStamped t;
      try {
        t = tf_buffer_.lookupTransform(options_.patient_frame, frame, ::ros::Time(0));
      } catch (const tf2::TransformException& e) {
        throw core::NotFound("no transform from '" + frame + "' to '" + options_.patient_frame +
                             "' for obstacle '" + obstacle + "': " + e.what());
      }
      geometry_msgs::Pose pose;
      pose.position.x = t.transform.translation.x;
      pose.position.y = t.transform.translation.y;
      pose.position.z = t.transform.translation.z;
      pose.orientation = t.transform.rotation;
      const core::Isometry3 iso = toIsometry(pose, "tf " + frame);
      CallbackLock lock(world_mutex_, lock_waiters_);
      world_->setObstaclePose(obstacle, iso);
    });
  }
}

void OrganModelNode::diagnosticsTimer(const ::ros::TimerEvent&) { updater_.update(); }

void OrganModelNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  const auto now = Clock::now();
  double sim_time = 0.0;
  std::size_t particles = 0;
  {
    CallbackLock lock(world_mutex_, lock_waiters_);
    sim_time = world_->time();
    particles = world_->particles().size();
  }
  const std::uint64_t steps = steps_;
  const double wall = std::chrono::duration<double>(now - diag_wall_).count();
  const double step_rate = wall > 0 ? static_cast<double>(steps - diag_steps_) / wall : 0.0;
  double rtf = wall > 0 ? (sim_time - diag_sim_time_) / wall : 0.0;
  if (rtf < 0) rtf = 0.0;  // a reset moved the clock back
  diag_steps_ = steps;
  diag_sim_time_ = sim_time;
  diag_wall_ = now;
  double drift = 0.0;
  std::string last_message;
  {
    std::lock_guard<std::mutex> lock(metrics_mutex_);
    drift = max_volume_drift_;
    last_message = last_step_message_;
  }
  const std::uint64_t refused = refused_steps_;
  std::string recovery;
  bool recovered_lately = false;
  {
    std::lock_guard<std::mutex> lock(metrics_mutex_);
    recovery = last_recovery_;
    recovered_lately = recoveries_ > 0 && now - last_recovery_at_ < std::chrono::seconds(30);
  }
  if (recovered_lately) {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "POM_WORLD_RECOVERED: " + recovery);
  } else if (paused_) {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "paused");
  } else if (options_.real_time && rtf < 0.9 * options_.time_scale && wall > 0.5) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "simulation slower than real time");
  } else if (refused > 0) {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "steps were refused: " + last_message);
  } else {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
  }
  status.add("step rate [1/s]", step_rate);
  status.add("real-time factor", rtf);
  status.add("simulated time [s]", sim_time);
  status.add("max volume drift [1]", drift);
  status.add("refused steps", refused);
  status.add("recoveries", static_cast<std::uint64_t>(recoveries_));
  if (!recovery.empty()) status.add("last recovery", recovery);
  status.add("sub-steps", static_cast<std::uint64_t>(substeps_));
  if (!scene_.targets.empty()) {
    status.add("targets skipped (not finite)", static_cast<std::uint64_t>(skipped_targets_));
    std::lock_guard<std::mutex> lock(metrics_mutex_);
    if (!last_skipped_target_.empty()) status.add("last target skipped", last_skipped_target_);
  }
  status.add("pacing restarts (fell behind)", static_cast<std::uint64_t>(late_));
  status.add("particles", particles);
  status.add("dt [s]", scene_.integrator.dt);
}

std::string OrganModelNode::recoverWorld(const std::string& last_refusal) {
  const std::string why = std::to_string(options_.recover_after_refused_steps) +
                          " steps refused in a row (last: " + last_refusal + ")";
  std::string done;
  // Models that were live before are restored as they are, not placed again.
  const core::OrganPlacementOptions placement = world_->placementOptions();
  core::OrganPlacementOptions unchecked = placement;
  unchecked.check = false;
  world_->setPlacementOptions(unchecked);
  if (previous_model_ && !last_replaced_organ_.empty()) {
    try {
      world_->replaceOrgan(last_replaced_organ_, *previous_model_);
      done = "organ '" + last_replaced_organ_ + "' rolled back to its previous model";
    } catch (const std::exception& e) {
      done.clear();
      ROS_ERROR("POM_WORLD_RECOVERY_FAILED: rolling '%s' back: %s", last_replaced_organ_.c_str(),
                e.what());
    }
    previous_model_.reset();
    last_replaced_organ_.clear();
  }
  if (done.empty()) {
    // Every organ back to its rest model, at the current time (obstacles and respiration keep
    // their drivers).
    std::size_t failed = 0;
    for (const std::string& organ : world_->organNames()) {
      try {
        const core::OrganReconstruction rest = world_->organReconstruction(organ);
        if (rest.particles.empty()) continue;
        world_->replaceOrgan(organ, rest);
      } catch (const std::exception& e) {  // never out of the simulation thread
        ++failed;
        ROS_ERROR("POM_WORLD_RECOVERY_FAILED: '%s' back to rest: %s", organ.c_str(), e.what());
      }
    }
    done = failed == 0 ? "every organ set back to rest"
                       : "every organ set back to rest but " + std::to_string(failed);
  }
  world_->setPlacementOptions(placement);
  markers_need_reset_ = true;
  ROS_ERROR("POM_WORLD_RECOVERED: %s: %s; the simulation goes on at t = %.4f s", why.c_str(),
            done.c_str(), world_->time());
  return why + ": " + done;
}

// ---------------------------------------------------------------------------------------------
// Subscriptions.

void OrganModelNode::respirationCallback(const msgs::RespirationSample::ConstPtr& msg) {
  guard("RESPIRATION", [&] {
    const RespirationInput in = fromMessage(*msg);
    // Queued, not applied here: the simulation thread applies it before its next step. Waiting
    // for the World lock in a subscription callback would keep the other spinner threads
    // busy-retrying the next sample (roscpp serialises the callbacks of one subscription).
    std::lock_guard<std::mutex> lock(input_mutex_);
    pending_samples_.push_back({in, msg->header.stamp});
    if (pending_samples_.size() > 1024) pending_samples_.pop_front();
  });
}

void OrganModelNode::applyPendingInputs() {
  std::deque<PendingSample> samples;
  {
    std::lock_guard<std::mutex> lock(input_mutex_);
    samples.swap(pending_samples_);
  }
  // Applied at the current simulated time (World::feedRespiration: the newest wins within a
  // step; ~max_respiration_rate bounds the amplitude's rate of change).
  for (const auto& p : samples) {
    try {
      world_->feedRespiration(p.input.amplitude, p.input.phase);
    } catch (const core::Error& e) {
      POM_THROTTLED(1.0, ROS_WARN("POM_RESPIRATION_REFUSED: %s: %s", core::errorCodeName(e.code()),
                                  e.what()));
      continue;
    }
    fed_respiration_stamp_ = p.stamp;
  }
}

void OrganModelNode::obstaclePosesCallback(const msgs::NamedPoseArray::ConstPtr& msg) {
  guard("OBSTACLE_POSES", [&] {
    std::vector<NamedIsometry> poses = fromMessage(*msg);
    const std::string& frame = msg->header.frame_id;
    if (!frame.empty() && frame != options_.patient_frame) {
      geometry_msgs::TransformStamped t;
      try {
        t = tf_buffer_.lookupTransform(options_.patient_frame, frame, ::ros::Time(0));
      } catch (const tf2::TransformException& e) {
        throw core::NotFound("no transform from '" + frame + "' to '" + options_.patient_frame +
                             "': " + e.what());
      }
      const core::Isometry3 to_patient = tf2::transformToEigen(t);
      for (auto& p : poses) p.pose = to_patient * p.pose;
    }
    CallbackLock lock(world_mutex_, lock_waiters_);
    for (const auto& p : poses) world_->setObstaclePose(p.name, p.pose);
  });
}

void OrganModelNode::boundaryMeshCallback(const msgs::NamedMesh::ConstPtr& msg) {
  guard("BOUNDARY_MESH", [&] {
    if (!msg->header.frame_id.empty() && msg->header.frame_id != options_.patient_frame) {
      throw core::InvalidArgument("boundary mesh in frame '" + msg->header.frame_id +
                                  "': must be in '" + options_.patient_frame + "'");
    }
    checkMeshSize(msg->mesh, options_);
    core::ReconstructRequest r;
    r.organ = msg->name;
    r.has_mesh = true;
    r.units = unitsField(msg->units);  // recorded in the model; the mesh is converted to m
    r.mesh = fromMessage(*msg).mesh;
    const msgs::ReconstructionReport report = reconstruct(r);
    ROS_INFO("POM_RECONSTRUCTED: %s from ~%s: %u particles in %.2f s", r.organ.c_str(),
             kBoundaryMeshTopic, report.particles, report.seconds);
  });
}

// ---------------------------------------------------------------------------------------------
// Services.

const core::OrganConfig& OrganModelNode::organConfig(const std::string& organ) const {
  for (const auto& o : scene_.organs) {
    if (o.name == organ) return o;
  }
  std::string names;
  for (const auto& o : scene_.organs) names += (names.empty() ? "" : ", ") + o.name;
  throw core::NotFound("unknown organ '" + organ + "' (organs: " + names + ")");
}

void OrganModelNode::holdReconstruction(const std::string& organ, std::uint64_t held_at) {
  std::unique_lock<std::mutex> lock(busy_mutex_);
  ROS_INFO("POM_TEST_HOLD: reconstruction held until ~test/release_reconstructions");
  // Bounded, so that a test that dies does not leave a spinner thread blocked for ever.
  released_.wait_for(lock, std::chrono::seconds(120), [&] {
    return release_generation_ != held_at || stop_ || cancel_requested_.count(organ) != 0;
  });
}

bool OrganModelNode::cancelRequested(const std::string& organ) {
  std::lock_guard<std::mutex> lock(busy_mutex_);
  return cancel_requested_.count(organ) != 0;
}

bool OrganModelNode::cancelReconstructionService(msgs::CancelReconstruction::Request& req,
                                                 msgs::CancelReconstruction::Response& res) {
  return answer("CANCEL_RECONSTRUCTION", res, [&] {
    if (!req.organ.empty()) organConfig(req.organ);  // NotFound naming the organs
    {
      std::lock_guard<std::mutex> lock(busy_mutex_);
      for (const std::string& organ : busy_organs_) {
        if (!req.organ.empty() && organ != req.organ) continue;
        cancel_requested_.insert(organ);
        res.cancelled.push_back(organ);
      }
    }
    released_.notify_all();  // a held reconstruction (test hook) wakes up to see it
    if (res.cancelled.empty()) {
      res.message = req.organ.empty() ? "no reconstruction is running"
                                      : "no reconstruction of '" + req.organ + "' is running";
      return;
    }
    std::string names;
    for (const auto& o : res.cancelled) names += (names.empty() ? "'" : ", '") + o + "'";
    res.message = "asked the reconstruction of " + names + " to stop";
    ROS_INFO("POM_CANCEL_REQUESTED: %s", res.message.c_str());
  });
}

bool OrganModelNode::releaseReconstructionsService(msgs::Trigger::Request&,
                                                   msgs::Trigger::Response& res) {
  return answer("TEST_RELEASE", res, [&] {
    std::size_t held = 0;
    {
      std::lock_guard<std::mutex> lock(busy_mutex_);
      ++release_generation_;
      held = busy_organs_.size();
    }
    released_.notify_all();
    res.message = "released " + std::to_string(held) + " reconstructions";
  });
}

msgs::ReconstructionReport OrganModelNode::reconstruct(const core::ReconstructRequest& request,
                                                       std::vector<std::string>* warnings) {
  const core::OrganConfig& config = organConfig(request.organ);
  BusyGuard busy(busy_mutex_, busy_organs_, cancel_requested_, request.organ, release_generation_);
  if (options_.test_hold_reconstructions) holdReconstruction(request.organ, busy.generation());
  if (cancelRequested(request.organ)) {
    throw core::Cancelled("reconstruction of '" + request.organ + "' cancelled by ~" +
                          kCancelReconstructionService +
                          " before it started; the previous model is kept");
  }
  core::ReconstructRequest r = request;
  r.max_file_bytes = static_cast<std::uint64_t>(options_.max_file_bytes);
  r.max_triangles = static_cast<std::size_t>(options_.max_request_triangles);
  r.extra_mesh_formats = options_.extra_mesh_formats;
  r.max_particles = static_cast<std::size_t>(options_.max_particles);
  r.threads = scene_.integrator.threads;  // the recipe of the World's start-up
  r.max_volume_change_factor = options_.max_volume_change_factor;
  const auto started = Clock::now();
  auto last_log = started - std::chrono::seconds(10);
  const std::string organ = request.organ;
  const double max_seconds = options_.max_reconstruction_seconds;
  // The long part, without the World lock: the simulation and publishing go on
  // meanwhile. The progress callback abandons the fill (by throwing) past
  // ~max_reconstruction_seconds and at shutdown.
  core::OrganReconstruction rec = core::runReconstruction(
      r, config,
      [&](const core::ReconstructionProgress& p) {
        const double elapsed = std::chrono::duration<double>(Clock::now() - started).count();
        if (stop_) {
          throw core::Error(core::ErrorCode::kBusy, "reconstruction of '" + organ +
                                                        "' abandoned: the node is shutting down");
        }
        if (cancelRequested(organ)) {
          std::ostringstream os;
          os << "reconstruction of '" << organ << "' cancelled by ~" << kCancelReconstructionService
             << " after " << elapsed << " s (" << p.particles << " particles, layer "
             << p.layer_name << " " << p.phase << "); the previous model is kept";
          throw core::Cancelled(os.str());
        }
        if (max_seconds > 0.0 && elapsed > max_seconds) {
          std::ostringstream os;
          os << "reconstruction of '" << organ << "' abandoned after " << elapsed
             << " s, above ~max_reconstruction_seconds = " << max_seconds << " s (" << p.particles
             << " particles, layer " << p.layer_name << " " << p.phase
             << "); the previous model is kept";
          throw core::LimitExceeded(os.str());
        }
        if (Clock::now() - last_log < std::chrono::seconds(1)) return;
        last_log = Clock::now();
        ROS_INFO("POM_PROGRESS: %s layer %s %s: %zu particles (%.0f%%)", organ.c_str(),
                 p.layer_name.c_str(), p.phase.c_str(), p.particles, 100.0 * p.fraction);
      },
      warnings);
  {
    CallbackLock lock(world_mutex_, lock_waiters_);
    const std::size_t others = world_->particles().size();
    if (others + rec.particles.size() > static_cast<std::size_t>(options_.max_particles)) {
      throw core::LimitExceeded(
          "the model would hold " + std::to_string(others + rec.particles.size()) +
          " particles, above max_particles " + std::to_string(options_.max_particles));
    }
    auto previous =
        std::make_unique<core::OrganReconstruction>(world_->organReconstruction(request.organ));
    world_->replaceOrgan(request.organ, rec);  // unchanged on throw
    const core::PlacementResult& placed = world_->lastPlacement();
    if (placed.moved > 0 && warnings) {
      std::ostringstream os;
      os << "relaxed against " << core::overlapText(placed.before) << ": " << placed.moved
         << " particles moved, at most " << placed.max_displacement * 1e3 << " mm, in "
         << placed.sweeps << " sweeps";
      warnings->push_back(os.str());
    }
    previous_model_ = std::move(previous);
    last_replaced_organ_ = request.organ;
    steps_since_replace_ = 0;
    markers_need_reset_ = true;
  }
  msgs::ReconstructionReport report = toMessage(rec.report, request.organ, rec.source);
  report_pub_.publish(report);
  return report;
}

bool OrganModelNode::reconstructService(msgs::Reconstruct::Request& req,
                                        msgs::Reconstruct::Response& res) {
  return answer("RECONSTRUCT", res, [&] {
    const bool has_mesh = !req.mesh.vertices.empty() || !req.mesh.triangles.empty();
    if (has_mesh && !req.mesh_uri.empty()) {
      throw core::InvalidArgument("give either 'mesh' or 'mesh_uri', not both");
    }
    if (!std::isfinite(req.precision) || req.precision < 0.0) {
      throw core::InvalidArgument("precision must be finite and >= 0 (0 = configured)");
    }
    core::ReconstructRequest r;
    r.organ = req.organ;
    organConfig(r.organ);             // NotFound before any work
    r.units = unitsField(req.units);  // unknown units refused here, before any work
    r.precision = req.precision;
    r.layers_yaml = req.layers_yaml;
    r.roi = req.roi;
    r.volume_change_intended = req.volume_change_intended;
    if (has_mesh) {
      checkMeshSize(req.mesh, options_);
      r.has_mesh = true;
      r.mesh =
          fromMessage(req.mesh, core::metresPerUnit(r.units.value_or(core::LengthUnit::kMetre)));
    } else if (!req.mesh_uri.empty()) {
      r.file = resolveAllowedPath(req.mesh_uri, options_.allowed_mesh_dirs, PathUse::kRead,
                                  static_cast<std::uintmax_t>(options_.max_file_bytes));
    }
    std::vector<std::string> warnings;
    res.report = reconstruct(r, &warnings);
    std::ostringstream os;
    os << "reconstructed '" << r.organ << "': " << res.report.particles << " particles in "
       << res.report.seconds << " s";
    // The mesh was usable but repaired or imperfect (open, inside-out, duplicate or degenerate
    // faces): the caller is told.
    for (std::size_t i = 0; i < warnings.size(); ++i) {
      os << (i == 0 ? "; warnings: " : "; ") << warnings[i];
    }
    res.message = os.str();
    if (!warnings.empty()) ROS_WARN_STREAM("POM_RECONSTRUCT_WARNING: " << res.message);
  });
}

bool OrganModelNode::setObstacleMotionService(msgs::SetObstacleMotion::Request& req,
                                              msgs::SetObstacleMotion::Response& res) {
  return answer("SET_OBSTACLE_MOTION", res, [&] {
    CallbackLock lock(world_mutex_, lock_waiters_);
    world_->setObstacleMotion(req.obstacle, req.motion_yaml);
    res.message = "motion of '" + req.obstacle + "' set";
  });
}

bool OrganModelNode::setRespirationService(msgs::SetRespiration::Request& req,
                                           msgs::SetRespiration::Response& res) {
  return answer("SET_RESPIRATION", res, [&] {
    CallbackLock lock(world_mutex_, lock_waiters_);
    world_->setRespiration(req.driver_yaml);  // forgets the live input
    res.message = "respiration driver set";
  });
}

bool OrganModelNode::addParticlesService(msgs::AddParticles::Request& req,
                                         msgs::AddParticles::Response& res) {
  return answer("ADD_PARTICLES", res, [&] {
    const core::Vec3 where = toVec3(req.where, "where");
    if (!(req.region_radius > 0.0) || !std::isfinite(req.region_radius)) {
      throw core::InvalidArgument("region_radius must be finite and > 0");
    }
    if (req.count <= 0) throw core::InvalidArgument("count must be > 0");
    CallbackLock lock(world_mutex_, lock_waiters_);
    if (static_cast<std::int64_t>(world_->particles().size()) + req.count >
        options_.max_particles) {
      throw core::LimitExceeded("adding " + std::to_string(req.count) +
                                " particles would exceed max_particles " +
                                std::to_string(options_.max_particles));
    }
    res.changed = world_->addParticles(req.organ, where, req.region_radius, req.count);
    markers_need_reset_ = true;
    res.message = "added " + std::to_string(res.changed) + " particles to '" + req.organ + "'";
  });
}

bool OrganModelNode::removeParticlesService(msgs::RemoveParticles::Request& req,
                                            msgs::RemoveParticles::Response& res) {
  return answer("REMOVE_PARTICLES", res, [&] {
    const core::Vec3 where = toVec3(req.where, "where");
    if (!(req.region_radius > 0.0) || !std::isfinite(req.region_radius)) {
      throw core::InvalidArgument("region_radius must be finite and > 0");
    }
    if (req.count <= 0) throw core::InvalidArgument("count must be > 0");
    CallbackLock lock(world_mutex_, lock_waiters_);
    res.changed = world_->removeParticles(req.organ, where, req.region_radius, req.count);
    markers_need_reset_ = true;
    res.message = "removed " + std::to_string(res.changed) + " particles from '" + req.organ + "'";
  });
}

void OrganModelNode::publishPredictedTargets(const msgs::TargetArray& current) {
  try {
    std::lock_guard<std::mutex> lock(prediction_mutex_);
    targets_predicted_pub_.publish(prediction_->predict(current));
  } catch (const core::Error& e) {
    POM_THROTTLED(5.0, ROS_WARN_STREAM("POM_PREDICTION_FAILED: " << e.what()));
  }
}

bool OrganModelNode::resetService(msgs::Reset::Request&, msgs::Reset::Response& res) {
  return answer("RESET", res, [&] {
    {
      CallbackLock lock(world_mutex_, lock_waiters_);
      world_->reset();  // a live respiration driver forgets its samples
      markers_need_reset_ = true;
    }
    rebase_ = true;
    res.message = "back to rest, time 0";
  });
}

bool OrganModelNode::getModelInfoService(msgs::GetModelInfo::Request& req,
                                         msgs::GetModelInfo::Response& res) {
  return answer("GET_MODEL_INFO", res, [&] {
    if (!req.organ.empty()) organConfig(req.organ);
    CallbackLock lock(world_mutex_, lock_waiters_);
    res.sim_time = world_->time();
    res.dt = world_->dt();
    res.paused = paused_;
    for (const auto& o : world_->obstacles()) res.obstacles.push_back(o.name);
    for (const auto& m : world_->metrics()) {
      if (!req.organ.empty() && m.name != req.organ) continue;
      res.states.push_back(toMessage(m));
      try {
        const auto& rec = world_->organReconstruction(m.name);
        res.reports.push_back(toMessage(rec.report, m.name, rec.source));
      } catch (const core::Error&) {
        msgs::ReconstructionReport empty;
        empty.organ = m.name;
        empty.boundary = "(no model)";
        res.reports.push_back(empty);
      }
    }
    res.message = std::to_string(res.states.size()) + " organs";
  });
}

bool OrganModelNode::saveModelService(msgs::SaveModel::Request& req,
                                      msgs::SaveModel::Response& res) {
  return answer("SAVE_MODEL", res, [&] {
    const std::string path =
        resolveAllowedPath(req.path, options_.allowed_model_dirs, PathUse::kWrite, 0);
    CallbackLock lock(world_mutex_, lock_waiters_);
    world_->save(path);
    res.message = "saved to " + path;
  });
}

bool OrganModelNode::loadModelService(msgs::LoadModel::Request& req,
                                      msgs::LoadModel::Response& res) {
  return answer("LOAD_MODEL", res, [&] {
    const std::string path =
        resolveAllowedPath(req.path, options_.allowed_model_dirs, PathUse::kRead,
                           static_cast<std::uintmax_t>(options_.max_file_bytes));
    {
      CallbackLock lock(world_mutex_, lock_waiters_);
      world_->load(path);  // validated; unchanged on throw
      markers_need_reset_ = true;
      previous_model_.reset();  // the suspect of a frozen World is the loaded model now
      last_replaced_organ_.clear();
    }
    rebase_ = true;
    res.message = "loaded " + path;
  });
}

bool OrganModelNode::pauseService(msgs::Trigger::Request&, msgs::Trigger::Response& res) {
  return answer("PAUSE", res, [&] {
    paused_ = true;
    // A step in progress ends before the answer; none starts after it (the simulation thread
    // checks paused_ under the World lock): the model is still from here on.
    CallbackLock lock(world_mutex_, lock_waiters_);
    res.message = "paused";
  });
}

bool OrganModelNode::resumeService(msgs::Trigger::Request&, msgs::Trigger::Response& res) {
  return answer("RESUME", res, [&] {
    paused_ = false;
    rebase_ = true;
    sim_wait_.notify_all();
    res.message = "running";
  });
}

bool OrganModelNode::computeMotionEnvelopeService(msgs::ComputeMotionEnvelope::Request& req,
                                                  msgs::ComputeMotionEnvelope::Response& res) {
  return answer("COMPUTE_MOTION_ENVELOPE", res, [&] {
    core::EnvelopeOptions o;
    if (req.cycles < 0)
      throw core::InvalidArgument("cycles must be >= 0 (got " + std::to_string(req.cycles) + ")");
    if (!(req.window >= 0.0) || !std::isfinite(req.window))
      throw core::InvalidArgument("window must be >= 0 and finite [s]");
    if (!(req.voxel > 0.0) || !std::isfinite(req.voxel))
      throw core::InvalidArgument("voxel must be > 0 and finite [m] (got " +
                                  std::to_string(req.voxel) + ")");
    if (!(req.sample_interval >= 0.0) || !std::isfinite(req.sample_interval))
      throw core::InvalidArgument("sample_interval must be >= 0 and finite [s]");
    o.cycles = req.cycles > 0 ? req.cycles : 1;
    o.window = req.window;
    o.voxel = req.voxel;
    if (req.sample_interval > 0.0) o.sample_interval = req.sample_interval;
    o.validate();
    if (envelope_running_.exchange(true))
      throw core::Error(core::ErrorCode::kBusy, "a motion envelope is already being computed");
    struct Clear {
      std::atomic<bool>& flag;
      ~Clear() { flag = false; }
    } clear{envelope_running_};
    // The copy is taken under the lock; everything else runs without it.
    std::unique_ptr<core::World> copy;
    std::unique_ptr<core::TargetTracker> tracker;
    {
      CallbackLock lock(world_mutex_, lock_waiters_);
      if (!targets_) targets_ = std::make_unique<core::TargetTracker>(*world_);
      targets_->sync(*world_);
      targets_->index(req.target);  // NOT_FOUND before the copy
      copy = std::make_unique<core::World>(*world_);
      tracker = std::make_unique<core::TargetTracker>(*targets_);
    }
    const core::MotionEnvelope env =
        core::computeMotionEnvelope(copy.get(), tracker.get(), req.target, o, &stop_);
    toMessage(env, &res);
    res.message = "envelope of '" + req.target + "': " + std::to_string(env.samples) +
                  " samples over " + std::to_string(env.window) + " s, ITV " +
                  std::to_string(env.itv_volume * 1e6) + " cm^3";
  });
}

}  // namespace particle_organ_model_ros

/// @file organ_model_node.hpp
/// The ROS node: a thin class that owns the core World and wires it to topics,
/// services, timers, tf and diagnostics (after cartographer_ros's Node).
/// Threads:
///  - the simulation thread steps the World at its dt, paced to real time
///  (times ~time_scale) or as
///    fast as possible (~real_time false);
///  - ROS callbacks (publish timer, services, subscriptions) run on an
///  AsyncSpinner.
/// Every access to the World holds `world_mutex_`, for short times only: the
/// publish timer copies a snapshot under the lock and builds the messages
/// outside it; ~reconstruct fills the new organ model without the lock and
/// swaps it in under the lock (a second ~reconstruct of the same organ while
/// one runs answers BUSY).
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "particle_organ_model/AddParticles.h"
#include "particle_organ_model/CancelReconstruction.h"
#include "particle_organ_model/ComputeMotionEnvelope.h"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/LoadModel.h"
#include "particle_organ_model/NamedMesh.h"
#include "particle_organ_model/NamedPoseArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/ReconstructionReport.h"
#include "particle_organ_model/RemoveParticles.h"
#include "particle_organ_model/Reset.h"
#include "particle_organ_model/RespirationSample.h"
#include "particle_organ_model/SaveModel.h"
#include "particle_organ_model/SetObstacleMotion.h"
#include "particle_organ_model/SetRespiration.h"
#include "particle_organ_model/TargetArray.h"
#include "particle_organ_model/Trigger.h"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/planning/target.hpp"
#include "particle_organ_model/core/recon/reconstruct_request.hpp"
#include "particle_organ_model/ros/msg_conversion.hpp"
#include "particle_organ_model/ros/node_options.hpp"
#include "particle_organ_model/ros/target_prediction.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;
namespace msgs = ::particle_organ_model;

class OrganModelNode {
 public:
  /// Reads the options (private parameters of `pnh`), loads the patient config,
  /// builds the World (reconstructing every organ unless ~reconstruct_on_start
  /// is false), advertises everything and starts the simulation thread.
  /// @throw core::Error (ConfigError naming the parameter or the config key and
  /// file, ParseError,
  ///        MeshDefect, ...) when the node cannot start; nothing is left
  ///        running then.
  OrganModelNode(const ::ros::NodeHandle& nh, const ::ros::NodeHandle& pnh);
  /// Stops the simulation thread and makes every running reconstruction abandon its fill at its
  /// next progress report (its service answers BUSY "the node is shutting down"). Call it before
  /// the spinner that runs the callbacks is stopped; the destructor calls it too.
  void requestStop();
  /// Stops the simulation thread and the timers.
  ~OrganModelNode();

  OrganModelNode(const OrganModelNode&) = delete;
  OrganModelNode& operator=(const OrganModelNode&) = delete;

  const NodeOptions& options() const { return options_; }

  /// Publishes ~targets_predicted from the TargetArray just published on ~targets (call it from
  /// the publish cycle, after ~targets): the same targets ~prediction_horizon seconds ahead,
  /// header stamp = state stamp + horizon (TargetPrediction). Bad values in `current` are logged
  /// (POM_PREDICTION_FAILED, throttled) and nothing is published for that cycle.
  void publishPredictedTargets(const particle_organ_model::TargetArray& current);

 private:
  /// What the publish timer copies from the World under the lock.
  struct Snapshot {
    ::ros::Time stamp;
    double sim_time = 0.0;
    double amplitude = 0.0;
    double phase = 0.0;
    bool paused = false;
    /// What is published from this snapshot, decided once (subscribers counted when it was
    /// taken: one arriving in between must not get a message built from data not copied).
    bool cloud_out = false, surfaces_out = false, markers_out = false;
    ::ros::Time respiration_stamp;            ///< latest respiration sample the state reflects
    std::vector<std::string> reconstructing;  ///< organs being reconstructed
    std::vector<std::string> organ_names;
    std::vector<std::vector<std::string>> layer_names;  ///< per organ (for the marker colours)
    core::ParticleSet particles;
    std::vector<core::NamedMesh> surfaces;
    std::vector<core::ObstacleView> obstacles;
    std::vector<core::OrganMetrics> metrics;
    bool targets_out = false;                ///< ~targets has subscribers
    std::vector<core::TargetState> targets;  ///< planning targets (config order)
  };

  // Threads and timers.
  void simulationLoop();
  /// Called by the simulation thread, under the World lock, after
  /// ~recover_after_refused_steps refused steps in a row: rolls the organ replaced last (fewer
  /// than kSuspectSteps good steps ago) back to its previous model, or else sets every organ back
  /// to rest at the current time; logs POM_WORLD_RECOVERED. @return what was done.
  std::string recoverWorld(const std::string& last_refusal);
  void publishTimer(const ::ros::TimerEvent& event);
  void followTfTimer(const ::ros::TimerEvent& event);
  void diagnosticsTimer(const ::ros::TimerEvent& event);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  Snapshot takeSnapshot();  ///< under world_mutex_ (taken here)
  void publishSnapshot(const Snapshot& s);

  /// Respiration samples received and not yet given to the World (applied by the simulation
  /// thread, under the World lock, before its next step).
  struct PendingSample {
    RespirationInput input;
    ::ros::Time stamp;
  };
  void applyPendingInputs();  ///< caller holds world_mutex_

  // Subscriptions.
  void respirationCallback(const msgs::RespirationSample::ConstPtr& msg);
  void obstaclePosesCallback(const msgs::NamedPoseArray::ConstPtr& msg);
  void boundaryMeshCallback(const msgs::NamedMesh::ConstPtr& msg);

  // Services.
  bool reconstructService(msgs::Reconstruct::Request& req, msgs::Reconstruct::Response& res);
  bool setObstacleMotionService(msgs::SetObstacleMotion::Request& req,
                                msgs::SetObstacleMotion::Response& res);
  bool setRespirationService(msgs::SetRespiration::Request& req,
                             msgs::SetRespiration::Response& res);
  bool addParticlesService(msgs::AddParticles::Request& req, msgs::AddParticles::Response& res);
  bool removeParticlesService(msgs::RemoveParticles::Request& req,
                              msgs::RemoveParticles::Response& res);
  bool resetService(msgs::Reset::Request& req, msgs::Reset::Response& res);
  bool getModelInfoService(msgs::GetModelInfo::Request& req, msgs::GetModelInfo::Response& res);
  bool saveModelService(msgs::SaveModel::Request& req, msgs::SaveModel::Response& res);
  bool loadModelService(msgs::LoadModel::Request& req, msgs::LoadModel::Response& res);
  bool pauseService(msgs::Trigger::Request& req, msgs::Trigger::Response& res);
  /// The motion envelope of a target on a copy of the World (the copy is taken under the lock,
  /// the sampling runs in this service thread without it). One at a time (BUSY).
  bool computeMotionEnvelopeService(msgs::ComputeMotionEnvelope::Request& req,
                                    msgs::ComputeMotionEnvelope::Response& res);
  /// The planning targets' states for a snapshot; binds the tracker first when needed (an organ
  /// reconstructed later). Caller holds world_mutex_.
  std::vector<core::TargetState> targetStates();
  bool resumeService(msgs::Trigger::Request& req, msgs::Trigger::Response& res);
  bool cancelReconstructionService(msgs::CancelReconstruction::Request& req,
                                   msgs::CancelReconstruction::Response& res);
  /// True when ~cancel_reconstruction asked the running reconstruction of `organ` to stop.
  bool cancelRequested(const std::string& organ);

  /// Validates the request, fills the organ off-lock, swaps it in. @throw
  /// core::Error.
  msgs::ReconstructionReport reconstruct(const core::ReconstructRequest& request,
                                         std::vector<std::string>* warnings = nullptr);
  /// Test hook (~test_hold_reconstructions): waits until ~test/release_reconstructions is called
  /// after this reconstruction was marked busy (generation `held_at`), or until it is cancelled.
  void holdReconstruction(const std::string& organ, std::uint64_t held_at);
  bool releaseReconstructionsService(msgs::Trigger::Request& req, msgs::Trigger::Response& res);
  /// Index of `organ` in the patient config. @throw core::NotFound naming it.
  const core::OrganConfig& organConfig(const std::string& organ) const;

  NodeOptions options_;
  core::SceneConfig scene_;
  std::string scene_dir_;  ///< directory of the patient config (relative paths
                           ///< in driver YAML)

  ::ros::NodeHandle nh_;
  ::ros::NodeHandle pnh_;

  mutable std::mutex world_mutex_;    ///< guards world_ and the members marked (W)
  std::atomic<int> lock_waiters_{0};  ///< callbacks waiting for world_mutex_ (the sim yields)
  std::unique_ptr<core::World> world_;
  ::ros::Time fed_respiration_stamp_;      ///< (W) latest sample given to the World
  ::ros::Time applied_respiration_stamp_;  ///< (W) latest sample whose amplitude a step has used
  bool markers_need_reset_ = true;         ///< (W) send DELETEALL with the next markers
  DisplayMeshCache marker_meshes_;         ///< clustered display meshes of ~markers (own lock)

  std::mutex input_mutex_;
  std::deque<PendingSample> pending_samples_;  ///< (input_mutex_)

  std::mutex busy_mutex_;
  std::set<std::string> busy_organs_;       ///< (busy_mutex_) organs being reconstructed
  std::uint64_t release_generation_ = 0;    ///< (busy_mutex_) ~test/release_reconstructions calls
  std::condition_variable released_;        ///< (busy_mutex_) signalled by a release or a cancel
  std::set<std::string> cancel_requested_;  ///< (busy_mutex_) busy organs asked to stop

  // Publishing thread (its own callback queue) and simulation thread.
  ::ros::CallbackQueue publish_queue_;
  std::thread publish_thread_;
  std::thread sim_thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> paused_{false};
  std::atomic<bool> rebase_{true};  ///< restart real-time pacing (after resume, reset, load)
  std::mutex sim_wait_mutex_;
  std::condition_variable sim_wait_;
  std::atomic<std::uint64_t> steps_{0};
  std::atomic<std::uint64_t> refused_steps_{0};
  std::atomic<std::uint64_t> substeps_{0};
  std::atomic<std::uint64_t> late_{0};  ///< pacing restarts because the simulation fell behind

  // Diagnostics window.
  std::uint64_t diag_steps_ = 0;
  double diag_sim_time_ = 0.0;
  std::chrono::steady_clock::time_point diag_wall_;
  std::mutex metrics_mutex_;
  double max_volume_drift_ = 0.0;  ///< largest |volume_ratio - 1| in the last snapshot
  std::string last_step_message_;

  // Recovery after ~recover_after_refused_steps refused steps in a row (simulation thread).
  int refused_in_a_row_ = 0;  ///< (simulation thread)
  /// (W) The organ replaced last (~reconstruct, ~boundary_mesh) and its model before that: the
  /// first suspect when the World stops stepping. Cleared once rolled back.
  std::string last_replaced_organ_;
  std::unique_ptr<core::OrganReconstruction> previous_model_;  ///< (W)
  std::size_t steps_since_replace_ = 0;                        ///< (W) good steps since then
  static constexpr std::size_t kSuspectSteps = 1000;           ///< then the suspect is forgotten
  std::atomic<std::uint64_t> recoveries_{0};
  std::string last_recovery_;                               ///< (metrics_mutex_)
  std::chrono::steady_clock::time_point last_recovery_at_;  ///< (metrics_mutex_)

  ::ros::Publisher particles_pub_, markers_pub_, surfaces_pub_, state_pub_, report_pub_;
  // Planning targets (the patient config's `targets`).
  ::ros::Publisher targets_pub_;                   ///< advertised only when the config has targets
  std::unique_ptr<core::TargetTracker> targets_;   ///< (W) null until the organs have particles
  std::atomic<bool> envelope_running_{false};      ///< a ~compute_motion_envelope is running
  std::atomic<std::uint64_t> skipped_targets_{0};  ///< non-finite targets not published
  std::string last_skipped_target_;                ///< (metrics_mutex_)
  ::ros::Publisher targets_predicted_pub_;         ///< advertised with targets_pub_
  std::mutex prediction_mutex_;
  std::unique_ptr<TargetPrediction> prediction_;  ///< (prediction_mutex_)
  ::ros::Subscriber respiration_sub_, obstacle_poses_sub_, boundary_mesh_sub_;
  std::vector<::ros::ServiceServer> services_;
  ::ros::Timer publish_timer_, follow_tf_timer_, diagnostics_timer_;

  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::StaticTransformBroadcaster static_broadcaster_;
  diagnostic_updater::Updater updater_;
};

}  // namespace particle_organ_model_ros

// The World: every organ's particles in one ParticleSet, their links (springs or generalized LJ,
// per-zone parameters), contact between organs (repulsive-only LJ), obstacles with drivers and
// the MODEL.md contact law, the respiration signal, filling/emptying, fracture, deformed and
// implicit surfaces, metrics, and step refusal with sub-stepping. This file is the public API;
// world_impl.hpp lists the files that implement it.
#include "particle_organ_model/core/anim/world.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "particle_organ_model/core/anim/particle_surface.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {
namespace {

/// As SceneConfig::validate: a respiration driver's scales 1 + e a must stay > 0 over the
/// signal's amplitude range. @throw ConfigError "<prefix>obstacle '<name>': motion.expansion: a
/// scale reaches s over the <range_name> amplitude range [lo, hi]; it must stay > 0<suffix>".
void requirePositiveScales(const std::string& obstacle, const MotionConfig& motion,
                           const std::pair<double, double>& range, const std::string& prefix,
                           const std::string& range_name, const std::string& suffix) {
  const double s_min = motion.smallestScale(range);
  if (s_min > 0.0) return;
  throw ConfigError(prefix + "obstacle '" + obstacle + "': motion.expansion: a scale reaches " +
                    formatNumber(s_min) + " over the " + range_name + " amplitude range [" +
                    formatNumber(range.first) + ", " + formatNumber(range.second) +
                    "]; it must stay > 0" + suffix);
}

}  // namespace

World::World(const SceneConfig& scene, bool reconstruct, Progress progress)
    : impl_(std::make_unique<Impl>(scene, reconstruct, progress)) {}
World::~World() = default;
World::World(const World& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
World& World::operator=(const World& o) {
  if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}

double World::time() const { return impl_->time; }
double World::dt() const { return impl_->scene.integrator.dt; }

StepReport World::step() {
  impl_->approachLiveTarget();
  return impl_->step();
}

StepReport World::advance(double duration) {
  if (!(duration >= 0.0) || !std::isfinite(duration))
    throw InvalidArgument("advance: duration must be >= 0 and finite");
  StepReport total;
  total.substeps = 1;
  const double end = impl_->time + duration - 1e-12 * std::max(1.0, duration);
  while (impl_->time < end) {
    impl_->approachLiveTarget();
    const StepReport r = impl_->step();
    total.substeps = std::max(total.substeps, r.substeps);
    total.refused_steps += r.refused_steps;
    if (!r.ok) {
      total.ok = false;
      total.message = r.message;
      return total;
    }
  }
  return total;
}

const ParticleSet& World::particles() const { return impl_->ps; }

std::vector<std::string> World::organNames() const {
  std::vector<std::string> n;
  for (const auto& o : impl_->organs) n.push_back(o.config.name);
  return n;
}

std::vector<OrganMetrics> World::metrics() const {
  std::vector<OrganMetrics> m;
  for (std::size_t k = 0; k < impl_->organs.size(); ++k)
    m.push_back(impl_->metrics(static_cast<int>(k)));
  return m;
}

OrganMetrics World::organMetrics(const std::string& organ) const {
  return impl_->metrics(impl_->organIndex(organ));
}

std::vector<NamedMesh> World::surfaces() const {
  std::vector<NamedMesh> out;
  for (std::size_t k = 0; k < impl_->organs.size(); ++k) {
    if (impl_->organs[k].rest_surface.vertices.empty()) continue;
    out.push_back({impl_->organs[k].config.name, impl_->deformedSurface(static_cast<int>(k))});
  }
  return out;
}

std::vector<NamedMesh> World::implicitSurfaces(bool all_organs) const {
  std::vector<NamedMesh> out;
  for (std::size_t k = 0; k < impl_->organs.size(); ++k) {
    const Impl::OrganRuntime& o = impl_->organs[k];
    if (!all_organs && !o.config.surface.implicit) continue;
    const std::vector<Index> idx = impl_->organParticles(static_cast<int>(k));
    if (idx.empty()) continue;
    ParticleSurfaceOptions opt;
    opt.cell = o.config.surface.implicit_cell;
    out.push_back({o.config.name, particleSurface(impl_->ps.position, impl_->ps.radius, idx, opt)});
  }
  return out;
}

std::vector<ObstacleView> World::obstacles() const {
  std::vector<ObstacleView> v;
  for (const auto& o : impl_->obstacles) v.push_back(o.view());
  return v;
}

void World::replaceOrgan(const std::string& organ, const OrganReconstruction& rec) {
  impl_->replaceOrgan(impl_->organIndex(organ), rec);
}

void World::setPlacementOptions(const OrganPlacementOptions& options) {
  options.validate();
  impl_->placement = options;
}
const OrganPlacementOptions& World::placementOptions() const { return impl_->placement; }
const PlacementResult& World::lastPlacement() const { return impl_->last_placement; }

const OrganReconstruction& World::organReconstruction(const std::string& organ) const {
  return impl_->organs[impl_->organIndex(organ)].rec;
}

void World::pushRespirationSample(double time_s, double amplitude, std::optional<double> phase) {
  impl_->respiration.pushSample(time_s, amplitude, phase);
}

void World::setRespiration(const std::string& yaml_driver) {
  RespirationConfig c = parseRespiration(yaml_driver, impl_->scene.base_dir);
  for (const Obstacle& ob : impl_->obstacles)
    requirePositiveScales(ob.name(), ob.config().motion, c.amplitudeRange(),
                          "respiration: ", "new respiration", " (the previous driver is kept)");
  RespirationSignal s(c);
  impl_->respiration = s;
  impl_->scene.respiration = c;
  impl_->obstacle_time = -1.0;
  impl_->forgetLiveInput();  // a new driver has no samples: a live one starts from its baseline
}

void World::feedRespiration(double amplitude, std::optional<double> phase) {
  if (!std::isfinite(amplitude) || (phase && !std::isfinite(*phase)))
    throw InvalidArgument("respiration sample: NaN/Inf value");
  Impl& w = *impl_;
  if (!(w.respiration_rate > 0.0)) {
    w.pushLive(amplitude, phase);
    return;
  }
  if (phase) w.pushLive(w.live_applied, phase);  // the phase at once, the amplitude rate-limited
  w.live_target = amplitude;
  w.live_pending = w.live_target != w.live_applied;
}

void World::setRespirationRateLimit(double rate) {
  if (!std::isfinite(rate) || rate < 0.0)
    throw InvalidArgument("respiration rate limit: must be finite and >= 0 (got " +
                          formatNumber(rate) + ")");
  impl_->respiration_rate = rate;
}

bool World::respirationInputSettled() const { return !impl_->live_pending; }

double World::respirationAmplitude() const { return impl_->respiration.amplitude(impl_->time); }
double World::respirationPhase() const { return impl_->respiration.phase(impl_->time); }

void World::setObstacleMotion(const std::string& obstacle, const std::string& yaml_motion) {
  const int k = impl_->obstacleIndex(obstacle);
  const MotionConfig motion = parseMotion(yaml_motion, impl_->scene.base_dir);
  requirePositiveScales(obstacle, motion, impl_->scene.respiration.amplitudeRange(), "",
                        "respiration", "");
  impl_->obstacles[k].setMotion(motion);
  impl_->obstacle_time = -1.0;
}

void World::setObstaclePose(const std::string& obstacle, const Isometry3& pose) {
  const int k = impl_->obstacleIndex(obstacle);
  impl_->obstacles[k].setExternalPose(pose);
}

int World::addParticles(const std::string& organ, const Vec3& where, double region_radius,
                        int count) {
  return impl_->addParticles(impl_->organIndex(organ), where, region_radius, count);
}

int World::removeParticles(const std::string& organ, const Vec3& where, double region_radius,
                           int count) {
  return impl_->removeParticles(impl_->organIndex(organ), where, region_radius, count);
}

void World::reset() {
  // The clock goes back to 0: a live driver forgets the samples it was given at later times (it
  // keeps samples in time order only) and starts again from its baseline, before the obstacles
  // are placed at time 0.
  if (impl_->scene.respiration.model == RespirationConfig::Model::kLive) {
    impl_->respiration = RespirationSignal(impl_->scene.respiration);
  }
  impl_->forgetLiveInput();
  impl_->rebuildAll();
  impl_->refreshPotentialEnergy();
}

const SceneConfig& World::scene() const { return impl_->scene; }
double World::potentialEnergy() const { return impl_->potentialEnergyNow(); }
double World::totalEnergy() const { return kineticEnergy(impl_->ps) + impl_->potentialEnergyNow(); }
const std::vector<Vec3>& World::restPositions() const { return impl_->rest; }
std::size_t World::stepCount() const { return impl_->steps; }
double World::springStepLimit() const { return impl_->springStepLimit(); }
void World::setThreads(int threads) {
  if (threads < 1 || threads > 256)
    throw InvalidArgument("setThreads: threads must be in [1, 256]");
  impl_->pool.threads = threads;
  impl_->scene.integrator.threads = threads;
}
void World::setTimeXpbdPhases(bool on) { impl_->xpbd_work.setTimePhases(on); }
const XpbdPhaseTimes& World::xpbdPhaseTimes() const { return impl_->xpbd_work.phaseTimes(); }

}  // namespace core
}  // namespace particle_organ_model

#include "particle_organ_model/core/calib/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const char* kLandmarkPrefix = "landmark:";

/// The organ (smallest rest volume) whose rest boundary contains p; "" when none does.
std::string innermostOrgan(const World& world, const Vec3& p, double margin = 0.0) {
  std::string best;
  double best_volume = kInf;
  for (const auto& m : world.metrics()) {
    const OrganReconstruction& rec = world.organReconstruction(m.name);
    if (!rec.boundary || !(rec.boundary->signedDistance(p) < -margin)) continue;
    const double v = rec.boundary->volume();
    if (v < best_volume) {
      best_volume = v;
      best = m.name;
    }
  }
  return best;
}

double toScaled(const ParameterSpec& p, double v) {
  if (p.log_scale)
    return (std::log(v) - std::log(p.lower)) / (std::log(p.upper) - std::log(p.lower));
  return (v - p.lower) / (p.upper - p.lower);
}

double fromScaled(const ParameterSpec& p, double u) {
  u = std::clamp(u, 0.0, 1.0);
  if (p.log_scale) return std::exp(std::log(p.lower) + u * (std::log(p.upper) - std::log(p.lower)));
  return p.lower + u * (p.upper - p.lower);
}

LandmarkResidual pool(const std::string& name, const std::vector<double>& d) {
  LandmarkResidual r;
  r.name = name;
  r.count = static_cast<int>(d.size());
  double s = 0.0, s2 = 0.0;
  for (double x : d) {
    s += x;
    s2 += x * x;
    r.max_mm = std::max(r.max_mm, x);
  }
  if (!d.empty()) {
    r.mean_mm = s / d.size();
    r.rms_mm = std::sqrt(s2 / d.size());
  }
  return r;
}

}  // namespace

void CalibrationOptions::validate() const {
  if (threads < 1 || threads > 256)
    throw InvalidArgument("calibration: threads must be in [1, 256]");
  if (trials < 1 || trials > 16) throw InvalidArgument("calibration: trials must be in [1, 16]");
  if (max_evaluations < 2) throw InvalidArgument("calibration: max_evaluations must be >= 2");
  if (!(ftol >= 0.0) || !std::isfinite(ftol))
    throw InvalidArgument("calibration: ftol must be >= 0");
  if (!(xtol >= 0.0) || !std::isfinite(xtol))
    throw InvalidArgument("calibration: xtol must be >= 0");
  if (!(fd_step > 0.0 && fd_step < 0.5))
    throw InvalidArgument("calibration: fd_step must be in (0, 0.5)");
}

CalibrationProblem::CalibrationProblem(const SceneConfig& scene, ObservationSet observations,
                                       std::vector<ParameterSpec> params,
                                       const std::vector<std::string>& holdout, bool fit_offsets,
                                       const std::vector<std::string>& simulated_organs)
    : scene_(scene),
      obs_(std::move(observations)),
      params_(std::move(params)),
      fit_offsets_(fit_offsets),
      simulated_(simulated_organs) {
  resolveParameters(scene_, &params_);
  const bool periodic = scene_.respiration.model == RespirationConfig::Model::kLujan ||
                        scene_.respiration.model == RespirationConfig::Model::kSinusoid;
  if (obs_.by_phase && !periodic)
    throw InvalidArgument(obs_.source +
                          ": phase observations need a periodic respiration model (lujan or "
                          "sinusoid) in the scene");
  // Times within the run.
  for (std::size_t k = 0; k < obs_.landmarks.size(); ++k) {
    for (std::size_t j = 0; j < obs_.landmarks[k].observations.size(); ++j) {
      const double t = observationTime(k, j);
      if (t > scene_.duration * (1.0 + 1e-9) + 1e-12) {
        const Observation& o = obs_.landmarks[k].observations[j];
        throw ParseError(obs_.source + ":" + std::to_string(o.line) + ": " +
                         (obs_.by_phase
                              ? "phase " + formatNumber(o.time) + " (at " + formatNumber(t) + " s)"
                              : "time " + formatNumber(t) + " s") +
                         " is outside the run [0, " + formatNumber(scene_.duration) + "] s");
      }
    }
  }
  for (const auto& h : holdout) {
    bool found = false;
    for (const auto& l : obs_.landmarks) found = found || l.name == h;
    if (!found)
      throw InvalidArgument("calibration: held-out landmark '" + h + "' is not in " + obs_.source);
  }
  // Bind: the innermost organ containing each landmark's time-0 observation.
  SceneConfig base = scene_;
  base.integrator.threads = 1;
  const World world(base);
  for (const auto& l : obs_.landmarks) {
    LandmarkBinding b;
    b.name = l.name;
    b.rest = l.observations.front().position;
    b.organ = innermostOrgan(world, b.rest);
    b.held_out = std::find(holdout.begin(), holdout.end(), l.name) != holdout.end();
    if (b.organ.empty()) {
      const Vec3 mm = b.rest * 1000.0;
      throw ParseError(obs_.source + ":" + std::to_string(l.observations.front().line) +
                       ": landmark '" + l.name + "' at (" + formatNumber(mm.x()) + ", " +
                       formatNumber(mm.y()) + ", " + formatNumber(mm.z()) +
                       ") mm is inside no organ");
    }
    bindings_.push_back(b);
  }
  for (const auto& o : scene_.organs)
    fills_.push_back(
        std::make_shared<const OrganReconstruction>(world.organReconstruction(o.name)));
  bool any_fitted = false;
  for (const auto& b : bindings_)
    any_fitted = any_fitted || (!b.held_out && obs_.landmarks.size() > 0);
  std::size_t fitted_obs = 0;
  for (std::size_t k = 0; k < bindings_.size(); ++k)
    if (!bindings_[k].held_out) fitted_obs += obs_.landmarks[k].observations.size() - 1;
  if (!any_fitted || fitted_obs == 0)
    throw InvalidArgument(
        "calibration: no fitted observation after time 0 (every landmark held "
        "out, or observed at time 0 only)");
  if (simulated_.empty()) return;
  std::string known, left_out;
  for (const auto& o : scene_.organs) {
    known += (known.empty() ? "" : ", ") + o.name;
    if (std::find(simulated_.begin(), simulated_.end(), o.name) == simulated_.end())
      left_out += (left_out.empty() ? "" : ", ") + o.name;
  }
  for (const auto& name : simulated_) {
    bool found = false;
    for (const auto& o : scene_.organs) found = found || o.name == name;
    if (!found)
      throw InvalidArgument("calibration: simulated organ '" + name + "' is not in the scene (" +
                            known + ")");
  }
  for (const auto& b : bindings_)
    if (std::find(simulated_.begin(), simulated_.end(), b.organ) == simulated_.end())
      throw InvalidArgument("calibration: landmark '" + b.name + "' is in organ '" + b.organ +
                            "', which is not simulated");
  if (left_out.empty()) return;
  // The left-out organs must not change the landmarks (checked at the start values).
  const LandmarkTrajectories whole = run(startValues(), true), part = run(startValues(), false);
  double worst = 0.0;
  for (std::size_t k = 0; k < whole.size(); ++k)
    for (std::size_t j = 0; j < whole[k].size(); ++j)
      worst = std::max(worst, (whole[k][j] - part[k][j]).norm());
  if (worst > 1e-9)
    throw InvalidArgument("calibration: leaving out " + left_out +
                          " changes the landmarks' trajectories at the start values by up to " +
                          formatNumber(worst * 1e3) +
                          " mm (they touch the simulated organs); simulate every organ");
}

double CalibrationProblem::observationTime(std::size_t k, std::size_t j) const {
  const double t = obs_.landmarks.at(k).observations.at(j).time;
  return obs_.by_phase ? t * scene_.respiration.period : t;
}

std::vector<double> CalibrationProblem::startValues() const {
  std::vector<double> v;
  for (const auto& p : params_) v.push_back(parameterValue(scene_, p.path));
  return v;
}

SceneConfig CalibrationProblem::sceneWith(const std::vector<double>& values) const {
  if (values.size() != params_.size())
    throw InvalidArgument("calibration: " + std::to_string(values.size()) + " values for " +
                          std::to_string(params_.size()) + " parameters");
  SceneConfig s = scene_;
  for (std::size_t i = 0; i < params_.size(); ++i)
    setParameterValue(&s, params_[i].path, values[i]);
  for (const auto& b : bindings_) {
    for (auto& o : s.organs) {
      if (o.name != b.organ) continue;
      TrackedPointConfig t;
      t.name = kLandmarkPrefix + b.name;
      t.position = b.rest;
      o.tracked_points.push_back(t);
    }
  }
  return s;
}

LandmarkTrajectories CalibrationProblem::simulate(const std::vector<double>& values) const {
  return run(values, simulated_.empty());
}

LandmarkTrajectories CalibrationProblem::run(const std::vector<double>& values,
                                             bool all_organs) const {
  SceneConfig s = sceneWith(values);
  s.integrator.threads = 1;  // evaluations run in parallel instead
  if (!all_organs) {
    auto out = [&](const std::string& organ) {
      return std::find(simulated_.begin(), simulated_.end(), organ) == simulated_.end();
    };
    s.organs.erase(std::remove_if(s.organs.begin(), s.organs.end(),
                                  [&](const OrganConfig& o) { return out(o.name); }),
                   s.organs.end());
    s.targets.erase(std::remove_if(s.targets.begin(), s.targets.end(),
                                   [&](const TargetConfig& t) { return out(t.organ); }),
                    s.targets.end());
    s.events.erase(std::remove_if(s.events.begin(), s.events.end(),
                                  [&](const EventConfig& e) { return out(e.organ); }),
                   s.events.end());
    s.tracked_points.clear();  // the scene's own points: not needed, maybe in a left-out organ
  }
  World world(s, /*reconstruct=*/false);
  for (const auto& o : s.organs) {
    std::size_t k = 0;
    while (scene_.organs[k].name != o.name) ++k;
    world.replaceOrgan(o.name, *fills_[k]);
  }
  // Observation times, ascending, with their (landmark, observation) indices.
  std::vector<std::pair<double, std::pair<std::size_t, std::size_t>>> order;
  for (std::size_t k = 0; k < obs_.landmarks.size(); ++k)
    for (std::size_t j = 0; j < obs_.landmarks[k].observations.size(); ++j)
      order.push_back({observationTime(k, j), {k, j}});
  std::sort(order.begin(), order.end());
  LandmarkTrajectories out(obs_.landmarks.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k].resize(obs_.landmarks[k].observations.size());
  const double dt = world.dt();
  std::size_t i = 0;
  while (i < order.size()) {
    const double t = order[i].first;
    while (world.time() < t - 0.5 * dt) {
      const StepReport r = world.step();
      if (!r.ok)
        throw NumericalError("calibration: the model failed at t = " + formatNumber(world.time()) +
                             " s: " + r.message);
    }
    std::map<std::string, OrganMetrics> metrics;
    for (; i < order.size() && order[i].first == t; ++i) {
      const auto [k, j] = order[i].second;
      const std::string& organ = bindings_[k].organ;
      auto it = metrics.find(organ);
      if (it == metrics.end()) it = metrics.emplace(organ, world.organMetrics(organ)).first;
      out[k][j] = it->second.tracked_points.at(kLandmarkPrefix + bindings_[k].name);
    }
  }
  return out;
}

std::vector<Vec3> CalibrationProblem::landmarkResiduals(const LandmarkTrajectories& model,
                                                        std::size_t k) const {
  const auto& o = obs_.landmarks[k].observations;
  std::vector<Vec3> d;
  Vec3 offset = Vec3::Zero();
  if (fit_offsets_) {
    for (std::size_t j = 0; j < o.size(); ++j) offset += o[j].position - model[k][j];
    offset /= static_cast<double>(o.size());
  }
  for (std::size_t j = fit_offsets_ ? 0 : 1; j < o.size(); ++j)
    d.push_back(1000.0 * (model[k][j] + offset - o[j].position));
  return d;
}

ResidualSummary CalibrationProblem::residuals(const LandmarkTrajectories& model) const {
  ResidualSummary s;
  std::vector<double> fitted, held;
  for (std::size_t k = 0; k < obs_.landmarks.size(); ++k) {
    std::vector<double> d;
    for (const Vec3& v : landmarkResiduals(model, k)) d.push_back(v.norm());
    LandmarkResidual r = pool(bindings_[k].name, d);
    r.held_out = bindings_[k].held_out;
    s.landmarks.push_back(r);
    std::vector<double>& to = r.held_out ? held : fitted;
    to.insert(to.end(), d.begin(), d.end());
  }
  s.fitted = pool("fitted", fitted);
  s.held_out = pool("held out", held);
  s.held_out.held_out = true;
  return s;
}

std::vector<double> CalibrationProblem::residualVector(const LandmarkTrajectories& model) const {
  std::vector<double> r;
  for (std::size_t k = 0; k < obs_.landmarks.size(); ++k) {
    if (bindings_[k].held_out) continue;
    for (const Vec3& d : landmarkResiduals(model, k)) r.insert(r.end(), {d.x(), d.y(), d.z()});
  }
  return r;
}

namespace {

struct Evaluation {
  bool ok = false;
  std::string error;
  LandmarkTrajectories model;
  Eigen::VectorXd r;
  double cost = kInf;  ///< 0.5 |r|^2 [mm^2]
};

class Evaluator {
 public:
  Evaluator(const CalibrationProblem& p, int threads, int max_evaluations)
      : problem_(p), pool_(threads), max_(max_evaluations) {}

  /// Evaluate the scaled points in parallel.
  std::vector<Evaluation> run(const std::vector<Eigen::VectorXd>& points) {
    std::vector<Evaluation> out(points.size());
    const int nt = pool_.threads();
    pool_.run([&](int t) {
      for (std::size_t i = t; i < points.size(); i += nt) {
        Evaluation& e = out[i];
        try {
          e.model = problem_.simulate(values(points[i]));
          const std::vector<double> r = problem_.residualVector(e.model);
          e.r = Eigen::Map<const Eigen::VectorXd>(r.data(), r.size());
          e.cost = 0.5 * e.r.squaredNorm();
          e.ok = std::isfinite(e.cost);
        } catch (const Error& ex) {
          e.error = ex.what();
        }
      }
    });
    count_ += static_cast<int>(points.size());
    return out;
  }

  std::vector<double> values(const Eigen::VectorXd& u) const {
    std::vector<double> v;
    for (std::size_t i = 0; i < problem_.parameters().size(); ++i)
      v.push_back(fromScaled(problem_.parameters()[i], u[i]));
    return v;
  }

  int count() const { return count_; }
  int left() const { return max_ - count_; }

 private:
  const CalibrationProblem& problem_;
  ThreadPool pool_;
  int max_;
  int count_ = 0;
};

/// Forward-difference Jacobian at u (the residual there is `base`); a step that would leave the
/// bounds goes backwards. @return false when an evaluation failed.
bool jacobian(Evaluator* ev, const Eigen::VectorXd& u, const Evaluation& base, double h,
              Eigen::MatrixXd* J) {
  const int P = static_cast<int>(u.size());
  std::vector<Eigen::VectorXd> pts;
  std::vector<double> steps;
  for (int i = 0; i < P; ++i) {
    Eigen::VectorXd v = u;
    const double s = u[i] + h <= 1.0 ? h : -h;
    v[i] += s;
    pts.push_back(v);
    steps.push_back(s);
  }
  const std::vector<Evaluation> e = ev->run(pts);
  J->resize(base.r.size(), P);
  for (int i = 0; i < P; ++i) {
    if (!e[i].ok) return false;
    J->col(i) = (e[i].r - base.r) / steps[i];
  }
  return true;
}

}  // namespace

CalibrationResult calibrate(const CalibrationProblem& problem, const CalibrationOptions& options,
                            const CalibrationProgress& progress) {
  options.validate();
  if (problem.parameters().empty())
    throw InvalidArgument(
        "calibration: no parameter to fit (--params or the scene's calibration block)");
  // A point bound to particles that rearrange does not move smoothly with the parameters
  // (docs/calibration.md, "The phantom"): finite differences of it are noise.
  std::string lj;
  for (const auto& b : problem.landmarks()) {
    if (b.held_out) continue;
    for (const auto& o : problem.scene().organs)
      if (o.name == b.organ && o.links.mode == LinkMode::kLennardJones)
        lj += (lj.empty() ? "" : ", ") + b.name + " (" + b.organ + ")";
  }
  if (!lj.empty())
    throw InvalidArgument(
        "calibration: landmarks in Lennard-Jones organs cannot be fitted: " + lj +
        "; the particles of such an organ rearrange, so a point bound to them does not move "
        "smoothly with the parameters and the finite differences are noise (docs/calibration.md)"
        "; hold them out to report their error");
  const auto t0 = std::chrono::steady_clock::now();
  const auto& params = problem.parameters();
  const int P = static_cast<int>(params.size());
  Evaluator ev(problem, options.threads, options.max_evaluations);
  CalibrationResult res;
  const std::vector<double> start = problem.startValues();
  Eigen::VectorXd u(P);
  for (int i = 0; i < P; ++i) u[i] = toScaled(params[i], start[i]);
  Evaluation cur = ev.run({u}).front();
  if (!cur.ok)
    throw NumericalError("calibration: the start values cannot be simulated: " + cur.error);
  res.before = problem.residuals(cur.model);
  double lambda = 1e-3;
  Eigen::MatrixXd J;
  res.stop_reason = "maximum evaluations reached";
  while (true) {
    if (ev.left() < P + 1) break;
    if (!jacobian(&ev, u, cur, options.fd_step, &J)) {
      res.stop_reason = "a finite-difference evaluation failed";
      break;
    }
    ++res.iterations;
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * cur.r;
    Eigen::VectorXd d = A.diagonal();
    const double dmax = std::max(d.maxCoeff(), 1e-300);
    for (int i = 0; i < P; ++i) d[i] = std::max(d[i], 1e-9 * dmax);
    bool accepted = false, converged = false;
    while (!accepted && ev.left() >= 1) {
      // Trial steps for several damping values at once (options.trials, whatever the threads).
      const int n = std::min(options.trials, ev.left());
      std::vector<Eigen::VectorXd> trials;
      std::vector<double> lambdas;
      for (int k = 0; k < n; ++k) {
        const double l = lambda * std::pow(4.0, k);
        Eigen::MatrixXd M = A;
        M.diagonal() += l * d;
        Eigen::VectorXd step = M.ldlt().solve(-g);
        trials.push_back((u + step).cwiseMax(0.0).cwiseMin(1.0));
        lambdas.push_back(l);
      }
      std::vector<Evaluation> e = ev.run(trials);
      int best = -1;
      for (int k = 0; k < n; ++k)
        if (e[k].ok && e[k].cost < cur.cost && (best < 0 || e[k].cost < e[best].cost)) best = k;
      if (best < 0) {
        lambda *= std::pow(4.0, n);
        if (lambda > 1e10) {
          res.stop_reason = "no decrease along the damped step";
          converged = true;
          break;
        }
        continue;
      }
      accepted = true;
      const double decrease = (cur.cost - e[best].cost) / std::max(cur.cost, 1e-300);
      const double move = (trials[best] - u).cwiseAbs().maxCoeff();
      u = trials[best];
      cur = std::move(e[best]);
      lambda = std::max(lambdas[best] / 3.0, 1e-9);
      if (decrease < options.ftol) {
        res.stop_reason = "cost decrease below ftol";
        converged = true;
      } else if (move < options.xtol) {
        res.stop_reason = "step below xtol";
        converged = true;
      }
    }
    if (progress) {
      const ResidualSummary s = problem.residuals(cur.model);
      progress(res.iterations, ev.count(), s.fitted.rms_mm, ev.values(u));
    }
    if (converged) break;
  }
  res.values = ev.values(u);
  res.after = problem.residuals(cur.model);
  // Sensitivities and uncertainties at the fitted point (a fresh Jacobian when evaluations allow).
  Eigen::MatrixXd Jf = J;
  if (ev.left() >= P) {
    Eigen::MatrixXd Jn;
    if (jacobian(&ev, u, cur, options.fd_step, &Jn)) Jf = Jn;
  }
  const int m = static_cast<int>(cur.r.size());
  const double s2 = m > P ? cur.r.squaredNorm() / (m - P) : kInf;
  Eigen::MatrixXd cov;
  bool singular = true;
  if (Jf.cols() == P && Jf.rows() == m) {
    const Eigen::MatrixXd A = Jf.transpose() * Jf;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
    if (lu.rank() == P) {
      cov = s2 * lu.inverse();
      singular = false;
    }
  }
  for (int i = 0; i < P; ++i) {
    FittedParameter f;
    f.spec = params[i];
    f.start = start[i];
    f.value = res.values[i];
    f.at_bound = u[i] < 1e-6 || u[i] > 1.0 - 1e-6;
    // du / d ln p
    const ParameterSpec& p = params[i];
    const double du_dlnp =
        p.log_scale ? 1.0 / (std::log(p.upper) - std::log(p.lower)) : f.value / (p.upper - p.lower);
    if (Jf.cols() == P && m > 0)
      f.sensitivity_mm = std::abs(du_dlnp) * Jf.col(i).norm() / std::sqrt(m);
    if (singular || !std::isfinite(s2)) {
      f.std_error = kInf;
    } else {
      const double su = std::sqrt(std::max(cov(i, i), 0.0));
      f.std_error = p.log_scale ? f.value * su * (std::log(p.upper) - std::log(p.lower))
                                : su * (p.upper - p.lower);
    }
    res.params.push_back(f);
  }
  res.evaluations = ev.count();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

ObservationSet synthesizeObservations(const SceneConfig& scene, int count,
                                      const std::vector<double>& times, double noise,
                                      std::uint64_t seed, double margin,
                                      const std::vector<std::string>& organs) {
  if (count < 1) throw InvalidArgument("synthesize: the landmark count must be >= 1");
  if (!(noise >= 0.0) || !std::isfinite(noise))
    throw InvalidArgument("synthesize: noise must be >= 0");
  for (double t : times)
    if (!(t > 0.0 && t <= scene.duration))
      throw InvalidArgument("synthesize: time " + formatNumber(t) + " s is outside the run (0, " +
                            formatNumber(scene.duration) + "] s");
  SceneConfig base = scene;
  base.integrator.threads = 1;
  const World world(base);
  std::string known;
  for (const auto& m : world.metrics()) known += (known.empty() ? "" : ", ") + m.name;
  for (const auto& name : organs) {
    bool found = false;
    for (const auto& m : world.metrics()) found = found || m.name == name;
    if (!found)
      throw InvalidArgument("synthesize: no organ '" + name + "' (organs: " + known + ")");
    if (!world.organReconstruction(name).boundary)
      throw InvalidArgument("synthesize: organ '" + name + "' has no boundary");
  }
  // The box to draw landmark k from: that of every organ, or of its organ in `organs`.
  auto boxOf = [&](const std::string& only) {
    Aabb box;
    for (const auto& m : world.metrics()) {
      const OrganReconstruction& rec = world.organReconstruction(m.name);
      if (!rec.boundary || (!only.empty() && m.name != only)) continue;
      const Aabb b = rec.boundary->bounds();
      box.extend(b.min);
      box.extend(b.max);
    }
    return box;
  };
  const Aabb all = boxOf("");
  if (!(all.min.x() <= all.max.x()))
    throw InvalidArgument("synthesize: the scene has no organ boundary");
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  ObservationSet set;
  set.source = "synthetic";
  set.units = 0.001;
  for (int k = 0; k < count; ++k) {
    // Equally many landmarks per listed organ (in turn), uniform inside it.
    const std::string only = organs.empty() ? "" : organs[k % organs.size()];
    const Aabb box = only.empty() ? all : boxOf(only);
    Vec3 p;
    int tries = 0;
    auto accepted = [&]() {
      const std::string o = innermostOrgan(world, p, margin);
      return only.empty() ? !o.empty() : o == only;
    };
    do {
      if (++tries > 100000)
        throw InvalidArgument("synthesize: no point inside " +
                              (only.empty() ? std::string("an organ") : "organ '" + only + "'") +
                              " found");
      p = box.min + Vec3(uni(rng), uni(rng), uni(rng)).cwiseProduct(box.max - box.min);
    } while (!accepted());
    LandmarkTrack track;
    track.name = "L" + std::to_string(k + 1);
    Observation o;
    o.position = p;
    track.observations.push_back(o);
    for (double t : times) {
      o.time = t;
      track.observations.push_back(o);
    }
    set.landmarks.push_back(track);
  }
  // The true trajectories (the model with the scene's values), then the noise.
  const CalibrationProblem problem(scene, set, {}, {});
  const LandmarkTrajectories x = problem.simulate({});
  for (std::size_t k = 0; k < set.landmarks.size(); ++k) {
    for (std::size_t j = 0; j < x[k].size(); ++j) {
      const Vec3 n(gauss(rng), gauss(rng), gauss(rng));
      set.landmarks[k].observations[j].position = x[k][j] + noise * n;
    }
  }
  return set;
}

}  // namespace core
}  // namespace particle_organ_model

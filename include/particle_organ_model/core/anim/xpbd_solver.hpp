/// @file xpbd_solver.hpp
/// A large-step position-based solver for the World: XPBD (Macklin, Mueller, Chentanez 2016,
/// "XPBD: Position-Based Simulation of Compliant Constrained Dynamics") with many sub-steps of one
/// constraint iteration each (Macklin et al. 2019, "Small Steps in Physics Simulation").
///
/// Per sub-step h = dt / substeps:
///   f = external forces (gravity, LJ links, ...) at x;  v <- (v + h f / m) / (1 + h c / m)
///   (viscous drag c implicit);  x_prev = x;  x <- x + h v
///   springs:  C = |x_j - x_i| - l, compliance alpha = 1 / ks, damping gamma = kd / (ks h):
///     dlambda = (-C - gamma grad C . (x - x_prev)) / ((1 + gamma)(w_i + w_j) + alpha / h^2),
///     x_i -= w_i u dlambda, x_j += w_j u dlambda (u = (x_j - x_i) / r; lambda reset per sub-step)
///   pairs:    particles of different organs at least R_i + R_j apart, of the same spring organ at
///             least `self_contact_scale` (R_i + R_j) apart (inequality, rigid)
///   volume:   C = V(q) - V_target on a closed mesh whose vertices q are bound linearly to
///             particles (q = q_rest + sum_p w_qp (x_p - x_p,rest), chain rule for grad_x V),
///             compliance V0 / K (K bulk modulus [Pa])
///   obstacles: C = phi(x) - R >= 0 along the obstacle normal; Coulomb friction limits the
///             tangential correction (relative to the obstacle) to mu times the normal one
///   v = (x - x_prev) / h; restitution on the normal velocity of the particles in contact.
/// Springs are projected Gauss-Seidel in colours (no two springs of a colour share a particle), so
/// that every colour runs in parallel and the result is the same for any thread count. The pairs
/// are projected Gauss-Seidel in the neighbour list's order, run in levels of pairs that share no
/// particle (a pair's level is one above the highest of the earlier pairs it shares a particle
/// with: every particle meets its pairs in list order, so the levels give the serial pass's bits),
/// the levels of more than 512 pairs in parallel. A volume term on a mesh of 8 192 triangles or
/// more runs in parallel with every sum in the serial order (per vertex its triangles ascending,
/// per particle its vertices ascending; V and the denominator summed on the calling thread).
/// Obstacles per particle. The neighbour-list rebuild runs on the pool too
/// (NeighborSearch::build). Every result is the same for any thread count.
///
/// Cost: per spring the factors w_i / D and w_j / D (D the denominator above) are computed once per
/// step (in one pass over the springs in index order), and the damping term is skipped when
/// kd = 0. The pair constraints walk a contact list
/// filtered from the neighbour list once per step: the pairs closer than l_min + s (s a skin of
/// kContactSkin times the smallest radius), refiltered in a sub-step only when some particle moved
/// more than s / 2 since (so that every pair closer than l_min is in it, in the neighbour list's
/// order: the same projections as over the whole list). Gravity (XpbdModel::gravity) is added
/// in the prediction, whose factors (implicit drag, h w m g) are computed once per step; the
/// refusal checks run inside the velocity loop. A caller that keeps an XpbdWorkspace across
/// steps allocates nothing per step.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

class Obstacle;
class ObstacleBroadPhase;
class SpringNetwork;
class NeighborSearch;
class ThreadPool;
class SurfaceBinding;

struct XpbdOptions {
  int substeps = 40;                                           ///< sub-steps per step, >= 1
  double max_speed = std::numeric_limits<double>::infinity();  ///< [m/s] a faster particle: refused
  /// [m/s] a pair constraint (contact between organs, anti-overlap) corrects at most this times h
  /// per sub-step, so that overlaps present at the start (organs pressed together at rest) are
  /// resolved over several sub-steps instead of becoming a velocity of overlap / h; a particle
  /// projected out of an obstacle leaves it at most this fast (the projection itself is whole).
  double max_depenetration_speed = 1.0;
  /// @throw InvalidArgument naming the field.
  void validate() const;
};

/// A global volume constraint of one organ.
struct XpbdVolume {
  const SurfaceBinding* binding = nullptr;           ///< mesh vertices -> particles
  const std::vector<Triangle>* triangles = nullptr;  ///< closed, outward oriented
  const std::vector<Vec3>* rest = nullptr;           ///< rest position of every particle [m]
  Vec3 reference = Vec3::Zero();                     ///< origin of the signed volume sum [m]
  double target_volume = 0.0;                        ///< V_target [m^3]
  double compliance = 0.0;                           ///< V0 / K [m^3 / Pa], >= 0
};

/// What the solver projects. Pointers may be null (nothing of that kind).
struct XpbdModel {
  const SpringNetwork* springs = nullptr;
  /// colourSprings(*springs, particles) kept by the caller across steps (null: coloured per step).
  const std::vector<std::vector<std::size_t>>* spring_colours = nullptr;
  const std::vector<Obstacle>* obstacles = nullptr;
  /// Per-particle candidate obstacles (null: every obstacle is asked); prepared by the solver
  /// before each sub-step's obstacle pass. The contacts are the same either way.
  ObstacleBroadPhase* broad_phase = nullptr;
  std::vector<XpbdVolume> volumes;
  /// Pair constraints from this list (updated per sub-step); null: none.
  NeighborSearch* neighbors = nullptr;
  /// Per organ: same-organ pairs closer than this times (R_i + R_j) are pushed apart (0: none,
  /// e.g. organs whose own LJ law keeps them apart).
  std::vector<double> self_contact_scale;
  const std::vector<double>* drag = nullptr;  ///< [N s/m] per particle (null: none)
  /// [m/s^2] uniform acceleration, added to every particle's force (m g) by the solver's
  /// prediction; its potential energy -sum m g . x at the last sub-step's start is added to
  /// XpbdResult::potential_energy.
  Vec3 gravity = Vec3::Zero();
};

/// External forces: on entry ps.force is zero; add the forces at (ps.position, ps.velocity, t);
/// return their potential energy [J].
using XpbdForces = std::function<double(ParticleSet& ps, double t)>;
/// Move the obstacles to time t [s].
using XpbdMoveObstacles = std::function<void(double t)>;

struct XpbdResult {
  bool ok = true;
  std::string message;          ///< why a step was refused (names the particle)
  double potential_energy = 0;  ///< [J] of the external forces at the last sub-step
  int substeps = 0;
};

/// Wall-clock seconds spent in each phase of xpbdStep, summed over the steps while timing is on
/// (XpbdWorkspace::setTimePhases). Measured on the calling thread: a parallel phase counts its
/// slowest chunk and the wait for it.
struct XpbdPhaseTimes {
  double setup = 0;         ///< per step: the start state, inverse masses, packed springs, ...
  double forces = 0;        ///< the external force callback
  double prediction = 0;    ///< prediction (and the last sub-step's gravity energy)
  double springs = 0;       ///< spring projections, colour by colour
  double pair_check = 0;    ///< the motion test that decides a refilter of the contact list
  double pair_filter = 0;   ///< the contact list's refilter (with the neighbour-list rebuild)
  double pair_project = 0;  ///< pair projections over the contact list
  double volume = 0;        ///< the volume terms
  double obstacles = 0;     ///< obstacles, velocities, restitution, refusal checks
  long steps = 0, substeps = 0;
  long filters = 0;         ///< contact-list filterings
  long contacts = 0;        ///< contact-list pairs, summed over the filterings
  long contact_levels = 0;  ///< groups of particle-disjoint pairs, summed over the filterings
  long largest_level = 0;   ///< pairs in the largest group of any filtering
  double total() const {
    return setup + forces + prediction + springs + pair_check + pair_filter + pair_project +
           volume + obstacles;
  }
};

/// Scratch memory of xpbdStep (per-particle buffers, the packed springs, the contact list), kept
/// by a caller across steps so that a step allocates nothing once the sizes have settled (a fresh
/// buffer of a few hundred kB per step costs its page faults again). Holds no state that changes
/// a result: a step with a used workspace gives the same bits as with a new one.
class XpbdWorkspace {
 public:
  XpbdWorkspace();
  ~XpbdWorkspace();
  /// A copy starts with empty buffers (they are scratch); it keeps the phase times and their flag.
  XpbdWorkspace(const XpbdWorkspace&);
  XpbdWorkspace& operator=(const XpbdWorkspace&);
  XpbdWorkspace(XpbdWorkspace&&) noexcept;
  XpbdWorkspace& operator=(XpbdWorkspace&&) noexcept;
  struct Data;
  Data& data() { return *d_; }
  /// Accumulate XpbdPhaseTimes from now on (true) or stop (false); the times are kept.
  void setTimePhases(bool on) { timing_ = on; }
  bool timingPhases() const { return timing_; }
  const XpbdPhaseTimes& phaseTimes() const { return times_; }
  XpbdPhaseTimes& phaseTimes() { return times_; }

 private:
  std::unique_ptr<Data> d_;
  bool timing_ = false;
  XpbdPhaseTimes times_;
};

/// One step dt [s] from time t. On refusal (a non-finite state, a speed above options.max_speed)
/// positions, velocities and forces are restored bitwise and the result says why.
/// `forces` may be empty (no external force but model.gravity).
/// @throw InvalidArgument for bad options or a non-finite model.gravity; whatever `forces` throws
/// (state restored first). `work` may be null (a workspace of the call's own).
XpbdResult xpbdStep(ParticleSet& ps, double t, double dt, const XpbdOptions& options,
                    const XpbdModel& model, const XpbdForces& forces,
                    const XpbdMoveObstacles& move_obstacles, ThreadPool* pool = nullptr,
                    XpbdWorkspace* work = nullptr);

/// Greedy edge colouring of the intact springs: colours[c] lists spring indices (ascending) of
/// which no two share a particle.
std::vector<std::vector<std::size_t>> colourSprings(const SpringNetwork& springs,
                                                    std::size_t particles);

/// Volume [m^3] enclosed by the bound mesh and its gradient with respect to every particle
/// (grad, resized to ps size; zero for unbound particles). Used by the explicit pressure force.
double boundVolume(const XpbdVolume& v, const std::vector<Vec3>& positions,
                   std::vector<Vec3>* grad = nullptr);

}  // namespace core
}  // namespace particle_organ_model

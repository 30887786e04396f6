#include "particle_organ_model/core/recon/organ_builder.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

namespace particle_organ_model {
namespace core {
namespace {

bool isIdentity(const Isometry3& t) {
  return t.matrix().isApprox(Eigen::Matrix4d::Identity(), 0.0);
}

BoundaryPtr posed(BoundaryPtr b, const Isometry3& pose) {
  if (isIdentity(pose)) return b;
  return std::make_shared<PosedBoundary>(std::move(b), pose);
}

BoundaryPtr boundaryFrom(const std::string& shape, const std::string& mesh_file, LengthUnit units,
                         const Isometry3& pose, const std::string& rtstruct_file = std::string(),
                         const std::string& roi = std::string()) {
  if (!shape.empty()) return posed(parseShape(shape), pose);
  if (!rtstruct_file.empty()) {
    // The ROI's closed contours (mm in the file, metres here), closed by shape-based
    // interpolation: the path of the node's ~reconstruct and `organ_tool reconstruct --roi`.
    ContourBoundaryOptions co;
    co.name = roi;
    return posed(std::make_shared<ContourBoundary>(
                     contourStackFromRoi(readRtStructRoi(rtstruct_file, roi)), co),
                 pose);
  }
  MeshLoadOptions lo;
  lo.read.units = units;
  lo.transform = pose;
  return MeshBoundary::load(mesh_file, lo);
}

}  // namespace

PosedBoundary::PosedBoundary(BoundaryPtr inner, const Isometry3& pose)
    : inner_(std::move(inner)), pose_(pose), inv_(pose.inverse()) {
  if (!inner_) throw InvalidArgument("posed boundary: null boundary");
}

double PosedBoundary::signedDistance(const Vec3& p) const {
  return inner_->signedDistance(inv_ * p);
}

void PosedBoundary::closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const {
  Vec3 c, n;
  inner_->closestPoint(inv_ * p, &c, &n);
  *closest = pose_ * c;
  *outward_normal = pose_.linear() * n;
}

bool PosedBoundary::inside(const Vec3& p) const { return inner_->inside(inv_ * p); }

Aabb PosedBoundary::bounds() const {
  const Aabb b = inner_->bounds();
  Aabb out;
  for (int i = 0; i < 8; ++i)
    out.extend(pose_ * Vec3((i & 1) ? b.max.x() : b.min.x(), (i & 2) ? b.max.y() : b.min.y(),
                            (i & 4) ? b.max.z() : b.min.z()));
  return out;
}

TriangleMesh PosedBoundary::toMesh(double resolution) const {
  TriangleMesh m = inner_->toMesh(resolution);
  for (auto& v : m.vertices) v = pose_ * v;
  return m;
}

std::string PosedBoundary::describe() const { return inner_->describe() + " (posed)"; }

BoundaryPtr makeOrganBoundary(const OrganConfig& organ) {
  if (organ.shape.empty() && organ.mesh_file.empty() && organ.rtstruct_file.empty())
    throw ConfigError("organ '" + organ.name + "': no shape, mesh or rtstruct boundary");
  return boundaryFrom(organ.shape, organ.mesh_file, organ.mesh_units, organ.pose,
                      organ.rtstruct_file, organ.roi);
}

BoundaryPtr makeZoneBoundary(const ZoneConfig& zone) {
  return boundaryFrom(zone.shape, zone.surface_file, zone.surface_units, zone.pose,
                      zone.rtstruct_file, zone.roi);
}

std::vector<Layer> organLayers(const OrganConfig& organ, const Boundary& boundary) {
  if (organ.layers.empty()) {
    Vec3 where;
    const double depth = deepestPoint(boundary, &where);
    if (organ.precision > depth) {
      throw InvalidArgument("organ '" + organ.name + "': precision " +
                            formatNumber(organ.precision) +
                            " m is larger than the organ (its deepest inner point is " +
                            formatNumber(depth) + " m from the boundary)");
    }
    LayerDefaults d;
    d.density = organ.density;
    return defaultLayers(organ.precision, depth, d);
  }
  return layersFromConfig(organ.layers, organ.density, "organ '" + organ.name + "'");
}

namespace {

/// Cells along the box's longest side of the reconstruction's depth grid (reconstruction.cpp),
/// so that a lattice fill reports the same deepest inner point as a reconstruction.
constexpr int kReconstructionDepthResolution = 24;

}  // namespace

OrganReconstruction latticeFill(const BoundaryPtr& boundary, const std::vector<Layer>& layers,
                                std::uint64_t seed, std::size_t max_particles, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!boundary) throw InvalidArgument("lattice fill: null boundary");
  validateLayers(layers);
  OrganReconstruction rec;
  rec.boundary = boundary;
  rec.layers = layers;
  rec.options.layers = layers;
  rec.options.seed = seed;
  rec.source = boundary->describe();
  const Aabb box = boundary->bounds();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleSet& ps = rec.particles;
  const Vec3 basis[4] = {Vec3(0, 0, 0), Vec3(0.5, 0.5, 0), Vec3(0.5, 0, 0.5), Vec3(0, 0.5, 0.5)};
  std::size_t candidates = 0;  // lattice nodes within the box, tested against the bands
  for (std::size_t li = 0; li < layers.size(); ++li) {
    const Layer& l = layers[li];
    const double a = 2.0 * std::sqrt(2.0) * l.radius;  // fcc cube edge; nn distance 2R
    // Inner particles already placed, for the overlap test.
    double inner_r = 0.0;
    for (std::size_t k = 0; k < ps.size(); ++k) inner_r = std::max(inner_r, ps.radius[k]);
    CellGrid grid;
    if (!ps.empty()) grid.build(ps.position, std::max(l.radius + inner_r, 1e-9));
    const Vec3 origin = box.min + a * Vec3(u(rng), u(rng), u(rng)) - Vec3::Constant(a);
    const Vec3 span = box.max - origin;
    const int nx = static_cast<int>(std::ceil(span.x() / a)) + 1;
    const int ny = static_cast<int>(std::ceil(span.y() / a)) + 1;
    const int nz = static_cast<int>(std::ceil(span.z() / a)) + 1;
    if (static_cast<double>(nx) * ny * nz * 4 > 4.0 * static_cast<double>(max_particles) + 1e6)
      throw LimitExceeded(
          "lattice fill: layer '" + l.name +
          "' would need more than max_particles = " + std::to_string(max_particles) + " particles");
    const double mass = l.particleMass();
    for (int ix = 0; ix < nx; ++ix)
      for (int iy = 0; iy < ny; ++iy)
        for (int iz = 0; iz < nz; ++iz)
          for (const Vec3& b : basis) {
            const Vec3 p = origin + a * (Vec3(ix, iy, iz) + b);
            if ((p.array() < box.min.array() - l.radius).any() ||
                (p.array() > box.max.array() + l.radius).any())
              continue;
            ++candidates;
            const double depth = -boundary->signedDistance(p);
            if (depth < l.band_min || depth >= l.band_max) continue;
            if (!ps.empty() && grid.size() > 0 && grid.anyWithin(p, 0.9 * (l.radius + inner_r)))
              continue;
            if (ps.size() >= max_particles)
              throw LimitExceeded("lattice fill: more than max_particles = " +
                                  std::to_string(max_particles) + " particles");
            ps.add(p, l.radius, mass, 0, static_cast<std::int32_t>(li),
                   static_cast<std::int32_t>(li),
                   li + 1 == layers.size() ? kFlagBoundary : kFlagNone);
          }
  }
  if (ps.empty()) throw InvalidArgument("lattice fill: no particle fits in " + rec.source);
  rec.surface = boundary->toMesh(std::max(layers.back().radius, 1e-4));
  // Measured like a reconstruction: coverage by the outermost layer against the skin radius,
  // and the deepest inner point by the reconstruction's own search (the same grid resolution).
  rec.options.threads = std::max(1, threads);
  rec.report = measureQuality(ps, layers, *boundary, rec.options.coverage_samples,
                              rec.options.coverage_tolerance, seed, rec.options.threads);
  rec.report.candidates = candidates;
  rec.report.accepted = ps.size();
  rec.report.max_depth = deepestPoint(*boundary, nullptr, kReconstructionDepthResolution);
  rec.report.threads = rec.options.threads;
  rec.report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rec;
}

OrganReconstruction buildOrganModel(const OrganConfig& organ, int threads,
                                    const OrganOverrides& overrides,
                                    const ReconstructionCallback& progress) {
  const bool relayered = !overrides.layers.empty() || overrides.precision > 0.0;
  if (!organ.model_file.empty() && !overrides.boundary) {
    if (relayered) {
      throw InvalidArgument("organ '" + organ.name + "' is loaded from the saved model " +
                            organ.model_file +
                            ": give a boundary to fill it with other layers or precision");
    }
    return loadModel(organ.model_file);
  }
  const BoundaryPtr boundary = overrides.boundary ? overrides.boundary : makeOrganBoundary(organ);
  OrganConfig recipe = organ;
  if (overrides.precision > 0.0) {
    recipe.layers.clear();
    recipe.precision = overrides.precision;
  }
  // An organ loaded from a model has neither layers nor precision: recon's default precision.
  if (recipe.layers.empty() && !(recipe.precision > 0.0)) {
    recipe.precision = ReconstructionOptions().precision;
  }
  std::vector<Layer> layers =
      overrides.layers.empty() ? organLayers(recipe, *boundary) : overrides.layers;
  OrganReconstruction rec;
  if (organ.fill == FillMode::kLattice) {
    rec = latticeFill(boundary, layers, organ.seed,
                      overrides.max_particles > 0 ? overrides.max_particles : kLatticeMaxParticles,
                      threads);
  } else {
    ReconstructionOptions o;
    o.layers = layers;
    o.seed = organ.seed;
    o.threads = threads;
    o.edge_radius_ratio = organ.edge_radius_ratio;
    if (recipe.precision > 0.0) o.precision = recipe.precision;
    if (overrides.max_particles > 0) o.max_particles = overrides.max_particles;
    rec = reconstruct(boundary, o, progress);
  }
  if (overrides.units) {
    rec.units = *overrides.units;
  } else {
    if (!organ.rtstruct_file.empty()) {
      rec.units = LengthUnit::kMillimetre;  // DICOM patient coordinates
    } else {
      rec.units = organ.mesh_file.empty() ? LengthUnit::kMetre : organ.mesh_units;
    }
  }
  return rec;
}

OrganReconstruction buildOrganModel(const OrganConfig& organ, int threads,
                                    const ReconstructionCallback& progress) {
  return buildOrganModel(organ, threads, OrganOverrides(), progress);
}

}  // namespace core
}  // namespace particle_organ_model

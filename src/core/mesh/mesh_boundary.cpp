#include "particle_organ_model/core/mesh/mesh_boundary.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

namespace particle_organ_model {
namespace core {

void MeshLoadOptions::validate() const {
  read.validate();
  validation.validate();
  const Mat3 r = transform.linear();
  if (!r.allFinite() || !transform.translation().allFinite()) {
    throw InvalidArgument("transform must be finite");
  }
  if ((r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-6 || r.determinant() <= 0) {
    throw InvalidArgument("transform must be rigid (a rotation and a translation, det = +1)");
  }
}

void MeshBoundaryOptions::validate() const {
  if (!(winding_beta >= 1.0) || !std::isfinite(winding_beta)) {
    throw InvalidArgument("winding_beta must be >= 1, got " + std::to_string(winding_beta));
  }
}

LoadedMesh loadMesh(const std::string& path, const MeshLoadOptions& options) {
  options.validate();
  LoadedMesh out;
  out.mesh = readMeshFile(path, options.read);
  MeshValidationOptions v = options.validation;
  v.display_unit = lengthUnitName(options.read.units);
  v.display_metres_per_unit = metresPerUnit(options.read.units);
  out.report = validateAndRepairMesh(&out.mesh, std::filesystem::path(path).filename().string(), v);
  transformVertices(&out.mesh, options.transform);
  out.report.bbox_m = boundingBox(out.mesh);
  return out;
}

MeshBoundary::MeshBoundary(TriangleMesh mesh, const std::string& name,
                           const MeshValidationOptions& validation,
                           const MeshBoundaryOptions& options)
    : options_(options) {
  options_.validate();
  report_ = validateAndRepairMesh(&mesh, name, validation);
  requireUsable(report_);
  mesh_ = std::move(mesh);
  init();
}

MeshBoundary::MeshBoundary(LoadedMesh loaded, const MeshBoundaryOptions& options)
    : mesh_(std::move(loaded.mesh)), report_(std::move(loaded.report)), options_(options) {
  options_.validate();
  requireUsable(report_);
  init();
}

std::shared_ptr<MeshBoundary> MeshBoundary::load(const std::string& path,
                                                 const MeshLoadOptions& load_options,
                                                 const MeshBoundaryOptions& options) {
  return std::make_shared<MeshBoundary>(loadMesh(path, load_options), options);
}

void MeshBoundary::init() {
  bvh_ = TriangleBvh(mesh_);
  const std::size_t nf = mesh_.triangles.size();
  face_normals_.resize(nf);
  vertex_normals_.assign(mesh_.vertices.size(), Vec3::Zero());
  for (std::size_t f = 0; f < nf; ++f) {
    const Triangle& t = mesh_.triangles[f];
    const Vec3 n2 =
        triangleAreaVector2(mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
    const double l = n2.norm();
    face_normals_[f] = l > 0.0 ? Vec3(n2 / l) : Vec3::Zero();
    // Angle-weighted vertex pseudo-normals (Thuermer and Wuethrich 1998).
    for (int k = 0; k < 3; ++k) {
      const Vec3 e1 = mesh_.vertices[t[(k + 1) % 3]] - mesh_.vertices[t[k]];
      const Vec3 e2 = mesh_.vertices[t[(k + 2) % 3]] - mesh_.vertices[t[k]];
      const double angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
      vertex_normals_[t[k]] += angle * face_normals_[f];
    }
  }
  // Edge pseudo-normals: the sum of the normals of the faces sharing the edge.
  edge_normals_.assign(nf, {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()});
  const EdgeTopology topo = buildEdgeTopology(mesh_);
  for (const MeshEdge& e : topo.edges) {
    Vec3 sum = Vec3::Zero();
    for (Index k = 0; k < e.face_count; ++k)
      sum += face_normals_[topo.edge_faces[e.first_face + k]];
    for (Index k = 0; k < e.face_count; ++k) {
      const Index f = topo.edge_faces[e.first_face + k];
      const Triangle& t = mesh_.triangles[f];
      for (int j = 0; j < 3; ++j) {
        const Index a = t[j], b = t[(j + 1) % 3];
        if (std::min(a, b) == e.v0 && std::max(a, b) == e.v1) edge_normals_[f][j] = sum;
      }
    }
  }
  // Radius of the bounded closest-point search of inside(): a few mean edge lengths, where the
  // exact search stays cheap.
  double edge_sum = 0.0;
  for (const Triangle& t : mesh_.triangles) {
    edge_sum += (mesh_.vertices[t[1]] - mesh_.vertices[t[0]]).norm() +
                (mesh_.vertices[t[2]] - mesh_.vertices[t[1]]).norm() +
                (mesh_.vertices[t[0]] - mesh_.vertices[t[2]]).norm();
  }
  near_radius_ = 10.0 * edge_sum / (3.0 * static_cast<double>(std::max<std::size_t>(nf, 1)));
  switch (options_.sign) {
    case MeshBoundaryOptions::Sign::kAuto:
      use_winding_ = !(report_.closed && report_.manifold && report_.oriented);
      break;
    case MeshBoundaryOptions::Sign::kPseudoNormal:
      use_winding_ = false;
      break;
    case MeshBoundaryOptions::Sign::kWindingNumber:
      use_winding_ = true;
      break;
  }
}

Vec3 MeshBoundary::pseudoNormal(const ClosestTriangleHit& hit) const {
  const Triangle& t = mesh_.triangles[hit.triangle];
  switch (hit.feature) {
    case TriangleFeature::kFace:
      return face_normals_[hit.triangle];
    case TriangleFeature::kVertex0:
      return vertex_normals_[t[0]];
    case TriangleFeature::kVertex1:
      return vertex_normals_[t[1]];
    case TriangleFeature::kVertex2:
      return vertex_normals_[t[2]];
    case TriangleFeature::kEdge01:
      return edge_normals_[hit.triangle][0];
    case TriangleFeature::kEdge12:
      return edge_normals_[hit.triangle][1];
    case TriangleFeature::kEdge20:
      return edge_normals_[hit.triangle][2];
  }
  return face_normals_[hit.triangle];
}

double MeshBoundary::sideOf(const Vec3& p, const ClosestTriangleHit& hit) const {
  if (use_winding_) return windingNumber(p) > 0.5 ? -1.0 : 1.0;
  return (p - hit.point).dot(pseudoNormal(hit)) < 0.0 ? -1.0 : 1.0;
}

namespace {
void requireFinite(const Vec3& p, const char* what) {
  if (!p.allFinite()) {
    throw InvalidArgument(std::string(what) + ": the query point has a NaN or Inf coordinate");
  }
}
}  // namespace

double MeshBoundary::signedDistance(const Vec3& p) const {
  requireFinite(p, "MeshBoundary::signedDistance");
  const ClosestTriangleHit hit = bvh_.closest(p);
  const double d = std::sqrt(hit.distance_sq);
  if (d == 0.0) return 0.0;
  return sideOf(p, hit) * d;
}

double MeshBoundary::clampedSignedDistance(const Vec3& p, double band) const {
  requireFinite(p, "MeshBoundary::clampedSignedDistance");
  if (!(band > 0.0)) throw InvalidArgument("clampedSignedDistance: band must be > 0");
  if (!std::isfinite(band)) return signedDistance(p);
  const ClosestTriangleHit hit = bvh_.closestWithin(p, band * band);
  if (hit.triangle < 0) return windingNumber(p) > 0.5 ? -band : band;
  const double d = std::sqrt(hit.distance_sq);
  if (d == 0.0) return 0.0;
  return sideOf(p, hit) * d;
}

void MeshBoundary::closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const {
  requireFinite(p, "MeshBoundary::closestPoint");
  const ClosestTriangleHit hit = bvh_.closest(p);
  if (closest) *closest = hit.point;
  if (!outward_normal) return;
  const double d = std::sqrt(hit.distance_sq);
  const double tiny = 1e-12 * std::max(report_.bbox_m.size().norm(), 1e-30);
  if (d > tiny) {
    *outward_normal = sideOf(p, hit) * (p - hit.point) / d;
  } else {
    const Vec3 n = pseudoNormal(hit);
    const double l = n.norm();
    *outward_normal = l > 0.0 ? Vec3(n / l) : face_normals_[hit.triangle];
  }
}

bool MeshBoundary::inside(const Vec3& p) const {
  requireFinite(p, "MeshBoundary::inside");
  // Closed mesh, point near the surface: the exact pseudo-normal sign of a closest-point search
  // bounded by near_radius_ (cheap there). Otherwise, and for open meshes, the hierarchical
  // winding number, whose cost does not grow deep inside (where an exact closest-point search
  // must look at every nearly equidistant triangle). For a closed mesh the winding number is 0
  // or 1 up to the far-field error (< 0.05 at beta = 2), so both agree.
  if (!use_winding_) {
    const ClosestTriangleHit hit = bvh_.closestWithin(p, near_radius_ * near_radius_);
    if (hit.triangle >= 0) return hit.distance_sq > 0.0 && sideOf(p, hit) < 0.0;
  }
  return windingNumber(p) > 0.5;
}

TriangleMesh MeshBoundary::toMesh(double /*resolution*/) const { return mesh_; }

std::vector<Vec3> MeshBoundary::sampleSurface(std::size_t count, std::uint64_t seed) const {
  std::vector<double> cumulative;
  cumulative.reserve(mesh_.triangles.size());
  double total = 0.0;
  for (const Triangle& t : mesh_.triangles) {
    total +=
        0.5 * triangleAreaVector2(mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]])
                  .norm();
    cumulative.push_back(total);
  }
  std::vector<Vec3> out;
  if (total <= 0.0) return out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  out.reserve(count);
  for (std::size_t k = 0; k < count; ++k) {
    std::size_t ti =
        std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * total) - cumulative.begin();
    ti = std::min(ti, mesh_.triangles.size() - 1);
    const Triangle& t = mesh_.triangles[ti];
    double s = u(rng), r = u(rng);
    if (s + r > 1.0) {
      s = 1.0 - s;
      r = 1.0 - r;
    }
    const Vec3& a = mesh_.vertices[t[0]];
    out.push_back(a + s * (mesh_.vertices[t[1]] - a) + r * (mesh_.vertices[t[2]] - a));
  }
  return out;
}

std::string MeshBoundary::describe() const {
  return "mesh " + report_.name + " (" + std::to_string(mesh_.triangles.size()) + " triangles" +
         (use_winding_ ? ", winding-number inside test" : "") + ")";
}

}  // namespace core
}  // namespace particle_organ_model

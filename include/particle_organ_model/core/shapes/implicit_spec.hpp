/// @file implicit_spec.hpp
/// Building implicit shapes from a one-line spec (`organ_tool reconstruct --shape`, scene files) or
/// from already-parsed key/value maps (scene YAML).
///
/// Spec grammar (whitespace is ignored; keys are case-sensitive; lengths in metres, angles in
/// degrees):
///
///     shape      := primitive | csg
///     primitive  := TYPE ':' params
///     csg        := ('union' | 'intersection' | 'difference') '(' shape ('|' shape)+ ')'
///                   [ ':' pose-params ]
///     params     := key '=' value (',' key '=' value)*
///     value      := number (';' number)*          (';' separates the components of a vector)
///
/// Primitive types and their keys (all required unless a default is given):
///     sphere:r=R
///     ellipsoid:a=A,b=B,c=C                  semi-axes along local x, y, z
///     box:x=X,y=Y,z=Z[,round=0]              FULL edge lengths; round = edge/corner radius
///     capsule:r=R,length=L                   L = cylindrical part along local z (total L + 2R)
///     torus:R=RMAJOR,r=RMINOR                axis = local z, r < R
///     superquadric:a=A,b=B,c=C,e1=E1,e2=E2   exponents in [0.05, 2]
/// Pose keys, for every shape (optional):
///     center=x;y;z                           translation [m] (default 0;0;0)
///     axis=x;y;z,angle_deg=DEG               rotation about `axis` (need not be unit) [deg]
/// The pose maps the shape's local frame into the parent frame (the patient frame, or the frame
/// of the enclosing CSG node): p = R(axis, angle) q + center.
///
/// Examples:
///     sphere:r=0.05,center=0;0;0.1
///     box:x=0.1,y=0.05,z=0.04,round=0.01,axis=0;0;1,angle_deg=30
///     difference(box:x=0.1,y=0.1,z=0.1 | sphere:r=0.06)
///     union(sphere:r=0.03,center=-0.02;0;0 | sphere:r=0.03,center=0.02;0;0):center=0;0;0.05
///
/// CSG nodes nest at most 64 levels deep.
/// Errors are InvalidArgument naming the bad key or value and its position in the spec.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

namespace particle_organ_model {
namespace core {

/// A parsed shape description (the tree of a spec, or what a YAML reader builds).
struct ShapeSpec {
  /// "sphere", "ellipsoid", "box", "capsule", "torus", "superquadric", "union", "intersection",
  /// "difference".
  std::string type;
  /// Shape parameters by key (see the file comment); no pose keys here.
  std::map<std::string, double> params;
  Vec3 center = Vec3::Zero();  ///< [m]
  Mat3 rotation = Mat3::Identity();
  std::vector<ShapeSpec> children;  ///< CSG operands (difference: the first minus the others)
};

/// The primitive type names, in the order of the documentation.
const std::vector<std::string>& implicitShapeTypes();

/// Parse a spec string into a tree (no shape built yet).
/// @throw InvalidArgument with the position and the bad token, key or value.
ShapeSpec parseShapeSpec(const std::string& spec);

/// Build a shape from a tree.
/// @throw InvalidArgument unknown type, unknown/missing key, bad value (names it).
ImplicitShapePtr buildShape(const ShapeSpec& spec);

/// parseShapeSpec + buildShape.
ImplicitShapePtr parseShape(const std::string& spec);

/// Build a primitive from its type and parameters (the YAML-friendly entry point).
/// @param type primitive type name (see the file comment)
/// @param params shape keys -> values [m]; unknown keys are an error
/// @param center translation [m]
/// @param rotation rotation matrix (orthonormal, det +1)
/// @throw InvalidArgument unknown type, unknown or missing key, bad value (names it).
ImplicitShapePtr makeShape(const std::string& type, const std::map<std::string, double>& params,
                           const Vec3& center = Vec3::Zero(),
                           const Mat3& rotation = Mat3::Identity());

/// Build a CSG node ("union", "intersection", "difference") of already built shapes.
/// @throw InvalidArgument unknown operation, fewer than 2 children.
ImplicitShapePtr makeCsg(const std::string& op, std::vector<ImplicitShapePtr> children,
                         const Vec3& center = Vec3::Zero(),
                         const Mat3& rotation = Mat3::Identity());

/// Rotation of `angle_deg` degrees about `axis` (normalised).
/// @throw InvalidArgument zero or non-finite axis, non-finite angle.
Mat3 rotationFromAxisAngle(const Vec3& axis, double angle_deg);

}  // namespace core
}  // namespace particle_organ_model

// Plausible organ sizes: the exact texts (size, bound, ratio, the units mix-up that explains it),
// the bounds themselves, and the options' validation.
#include "particle_organ_model/core/recon/plausibility.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A box [0, size] (its diagonal is |size|).
Aabb box(const Vec3& size) {
  Aabb b;
  b.extend(Vec3::Zero());
  b.extend(size);
  return b;
}

// A 30 x 40 x 120 mm liver: diagonal 130 mm, volume 1.44e-4 m^3.
const Vec3 kLiver(0.03, 0.04, 0.12);
const double kLiverVolume = 0.03 * 0.04 * 0.12;

TEST(Plausibility, ARightSizedOrganIsPlausible) {
  EXPECT_EQ("", implausibleOrganSize(box(kLiver), kLiverVolume, "liver.stl"));
  EXPECT_NO_THROW(requirePlausibleOrganSize(box(kLiver), kLiverVolume, "liver.stl"));
  // A negative volume means "not checked".
  EXPECT_EQ("", implausibleOrganSize(box(kLiver), -1.0, "liver.stl"));
}

TEST(Plausibility, MillimetresReadAsMetresAreNamed) {
  const std::string why = implausibleOrganSize(box(1000.0 * kLiver), kLiverVolume, "liver.stl");
  EXPECT_EQ(
      "liver.stl: implausible organ size: bounding-box diagonal 130 m is above the maximum 1 m "
      "(130 times too big; a file in mm read as m?)",
      why);
  try {
    requirePlausibleOrganSize(box(1000.0 * kLiver), kLiverVolume, "liver.stl");
    ADD_FAILURE() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(why, e.what());
    EXPECT_EQ(ErrorCode::kInvalidArgument, e.code());
  }
}

TEST(Plausibility, MetresReadAsMillimetresAreNamed) {
  EXPECT_EQ(
      "liver.stl: implausible organ size: bounding-box diagonal 0.00013 m is below the minimum "
      "0.005 m (0.026 times too small; a file in m read as mm?)",
      implausibleOrganSize(box(1e-3 * kLiver), kLiverVolume, "liver.stl"));
}

TEST(Plausibility, TheFirstMixupThatFitsIsTheHint) {
  // 13 m: both "mm read as m" (13 mm) and "cm read as m" (13 cm) fit; mm <-> m is listed first.
  EXPECT_EQ(
      "kidney: implausible organ size: bounding-box diagonal 13 m is above the maximum 1 m "
      "(13 times too big; a file in mm read as m?)",
      implausibleOrganSize(box(100.0 * kLiver), kLiverVolume, "kidney"));
  // 2.6 m fits only "mm read as cm" (26 cm).
  EXPECT_EQ(
      "kidney: implausible organ size: bounding-box diagonal 2.6 m is above the maximum 1 m "
      "(2.6 times too big; a file in mm read as cm?)",
      implausibleOrganSize(box(20.0 * kLiver), kLiverVolume, "kidney"));
  // No power of ten brings 1300 km back: no hint.
  EXPECT_EQ(
      "kidney: implausible organ size: bounding-box diagonal 1.3e+06 m is above the maximum 1 m "
      "(1.3e+06 times too big)",
      implausibleOrganSize(box(1e7 * kLiver), kLiverVolume, "kidney"));
}

TEST(Plausibility, VolumeBoundsWithTheirHints) {
  EXPECT_EQ(
      "organ: implausible organ size: volume 0.5 m^3 is above the maximum 0.2 m^3 "
      "(2.5 times too big; a file in mm read as cm?)",
      implausibleOrganSize(box(kLiver), 0.5, ""));
  EXPECT_EQ(
      "organ: implausible organ size: volume 1e-09 m^3 is below the minimum 1e-08 m^3 "
      "(0.1 times too small; a file in cm read as mm?)",
      implausibleOrganSize(box(kLiver), 1e-9, ""));
  EXPECT_EQ("liver: implausible organ size: the volume is not finite",
            implausibleOrganSize(box(kLiver), kNaN, "liver"));
  EXPECT_EQ("liver: implausible organ size: the volume is not finite",
            implausibleOrganSize(box(kLiver), kInf, "liver"));
}

TEST(Plausibility, EmptyOrNonFiniteBoxes) {
  const std::string expected =
      "organ: implausible organ size: the bounding box is empty or not finite";
  EXPECT_EQ(expected, implausibleOrganSize(Aabb(), kLiverVolume, ""));
  Aabb inf = box(kLiver);
  inf.max.x() = kInf;
  EXPECT_EQ(expected, implausibleOrganSize(inf, kLiverVolume, ""));
  Aabb nan = box(kLiver);
  nan.min.y() = kNaN;
  EXPECT_EQ(expected, implausibleOrganSize(nan, kLiverVolume, ""));
  EXPECT_THROW(requirePlausibleOrganSize(Aabb(), kLiverVolume, ""), InvalidArgument);
}

TEST(Plausibility, BoundsAreInclusive) {
  // Both bounds equal to the size: plausible (the comparisons are strict).
  PlausibilityOptions o;
  o.min_diagonal = o.max_diagonal = kLiver.norm();
  o.min_volume = o.max_volume = kLiverVolume;
  EXPECT_EQ("", implausibleOrganSize(box(kLiver), kLiverVolume, "liver", o));
  o.max_volume = std::nextafter(kLiverVolume, 0.0);
  o.min_volume = 0.0;
  EXPECT_NE("", implausibleOrganSize(box(kLiver), kLiverVolume, "liver", o));
}

TEST(Plausibility, DisabledBoundsAndCustomBounds) {
  PlausibilityOptions off;
  off.min_diagonal = 0.0;
  off.max_diagonal = kInf;
  off.min_volume = 0.0;
  off.max_volume = kInf;
  EXPECT_EQ("", implausibleOrganSize(box(1e7 * kLiver), 1e9, "any", off));
  EXPECT_EQ("", implausibleOrganSize(box(1e-7 * kLiver), 0.0, "any", off));
  // A mouse phantom: organs of a few mm.
  PlausibilityOptions mouse;
  mouse.min_diagonal = 0.001;
  mouse.max_diagonal = 0.01;
  EXPECT_EQ("", implausibleOrganSize(box(0.05 * kLiver), 1e-8, "mouse liver", mouse));
  EXPECT_EQ(
      "mouse liver: implausible organ size: bounding-box diagonal 0.13 m is above the maximum "
      "0.01 m (13 times too big; a file in cm read as m?)",
      implausibleOrganSize(box(kLiver), 1e-8, "mouse liver", mouse));
}

TEST(Plausibility, BadOptionsNameTheKey) {
  auto message = [](const PlausibilityOptions& o) {
    try {
      o.validate();
    } catch (const ConfigError& e) {
      EXPECT_EQ(ErrorCode::kConfigError, e.code());
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  PlausibilityOptions o;
  EXPECT_EQ("no exception", message(o));
  o.min_diagonal = -1.0;
  EXPECT_EQ("plausibility.min_diagonal: must be >= 0", message(o));
  o = PlausibilityOptions();
  o.max_diagonal = kNaN;
  EXPECT_EQ("plausibility.max_diagonal: must be >= 0", message(o));
  o = PlausibilityOptions();
  o.min_volume = kNaN;
  EXPECT_EQ("plausibility.min_volume: must be >= 0", message(o));
  o = PlausibilityOptions();
  o.max_volume = -0.1;
  EXPECT_EQ("plausibility.max_volume: must be >= 0", message(o));
  o = PlausibilityOptions();
  o.min_diagonal = 2.0;
  EXPECT_EQ("plausibility.min_diagonal: must be <= max_diagonal", message(o));
  o = PlausibilityOptions();
  o.min_volume = 1.0;
  EXPECT_EQ("plausibility.min_volume: must be <= max_volume", message(o));
  // The size functions validate their options first.
  EXPECT_THROW(implausibleOrganSize(box(kLiver), kLiverVolume, "liver", o), ConfigError);
}

TEST(Plausibility, ABoundaryIsCheckedByItsBoundsAndVolume) {
  // A sphere of radius 5 cm: diagonal 2 sqrt(3) 0.05 = 0.173 m, volume 5.2e-4 m^3.
  const BoundaryPtr ok = parseShape("sphere:r=0.05");
  EXPECT_NO_THROW(requirePlausibleOrganSize(*ok, "sphere"));
  // 50 m (a radius in mm read as m): diagonal 173 m.
  const BoundaryPtr big = parseShape("sphere:r=50");
  try {
    requirePlausibleOrganSize(*big, "sphere");
    ADD_FAILURE() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(
        "sphere: implausible organ size: bounding-box diagonal 173 m is above the maximum 1 m "
        "(173 times too big; a file in mm read as m?)",
        std::string(e.what()));
  }
  // The volume bound alone: a 0.5 m sphere (diagonal 1.73 m > 1 m is caught first) with the
  // diagonal bound lifted.
  PlausibilityOptions o;
  o.max_diagonal = 2.0;
  const BoundaryPtr ball = parseShape("sphere:r=0.5");
  try {
    requirePlausibleOrganSize(*ball, "ball", o);
    ADD_FAILURE() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(
        "ball: implausible organ size: volume 0.524 m^3 is above the maximum 0.2 m^3 "
        "(2.62 times too big; a file in mm read as cm?)",
        std::string(e.what()));
  }
}

}  // namespace

TEST(Plausibility, ABoundaryFarFromTheConfiguredVolumeIsRefusedUnlessWithinTheFactor) {
  // Issue 18's open tetrahedron had 1/80 of the configured liver's volume.
  const std::string name = "mesh of organ 'liver'", ref = "the configured boundary of 'liver'";
  try {
    requireSimilarVolume(kLiverVolume / 80.0, kLiverVolume, 5.0, name, ref);
    FAIL() << "80 times too small was taken";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(
        "mesh of organ 'liver' encloses 1.8e-06 m^3, 80 times less than the configured boundary "
        "of 'liver' (0.000144 m^3), beyond the factor 5 allowed; set volume_change_intended if "
        "that is meant",
        std::string(e.what()));
  }
  try {
    requireSimilarVolume(kLiverVolume * 80.0, kLiverVolume, 5.0, name, ref);
    FAIL() << "80 times too big was taken";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(
        "mesh of organ 'liver' encloses 0.01152 m^3, 80 times more than the configured boundary "
        "of 'liver' (0.000144 m^3), beyond the factor 5 allowed; set volume_change_intended if "
        "that is meant",
        std::string(e.what()));
  }
  // Within the factor either way: taken; a larger factor takes the 80 times.
  EXPECT_NO_THROW(requireSimilarVolume(kLiverVolume / 4.99, kLiverVolume, 5.0, name, ref));
  EXPECT_NO_THROW(requireSimilarVolume(kLiverVolume * 4.99, kLiverVolume, 5.0, name, ref));
  EXPECT_THROW(requireSimilarVolume(kLiverVolume / 5.01, kLiverVolume, 5.0, name, ref),
               InvalidArgument);
  EXPECT_NO_THROW(requireSimilarVolume(kLiverVolume / 80.0, kLiverVolume, 100.0, name, ref));
  EXPECT_THROW(requireSimilarVolume(0.0, kLiverVolume, 5.0, name, ref), InvalidArgument);
  EXPECT_THROW(requireSimilarVolume(kLiverVolume, kLiverVolume, 0.5, name, ref), ConfigError);
}

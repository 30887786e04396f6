// The observation CSV (core/calib/observations.hpp): units, sorting, and the refusals with the
// line they name.
#include "particle_organ_model/core/calib/observations.hpp"

#include <gtest/gtest.h>

#include <string>

namespace pom = particle_organ_model::core;

namespace {

std::string parseError(const std::string& text) {
  try {
    pom::parseObservations(text, "obs.csv");
  } catch (const pom::ParseError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Observations, MillimetresToMetresSortedByTime) {
  const pom::ObservationSet s = pom::parseObservations(
      "# a comment\n# units: mm\nname,time,x,y,z\nB,0.5,1,2,3\nA,0,0,0,10\nB,0,1,2,0\n"
      "A,0.25,0,0,12.5\n",
      "obs.csv");
  EXPECT_FALSE(s.by_phase);
  EXPECT_EQ(s.units, pom::LengthUnit::kMillimetre);
  ASSERT_EQ(s.landmarks.size(), 2u);
  EXPECT_EQ(s.landmarks[0].name, "B");  // order of first appearance
  ASSERT_EQ(s.landmarks[0].observations.size(), 2u);
  EXPECT_EQ(s.landmarks[0].observations[0].time, 0.0);  // sorted
  EXPECT_EQ(s.landmarks[0].observations[0].line, 6);
  EXPECT_DOUBLE_EQ(s.landmarks[0].observations[1].position.z(), 0.003);
  EXPECT_DOUBLE_EQ(s.landmarks[1].observations[1].position.z(), 0.0125);
  EXPECT_EQ(s.fittedObservationCount(), 2u);
}

TEST(Observations, RoundTripThroughFormat) {
  const pom::ObservationSet a = pom::parseObservations(
      "# units: m\nname,phase,x,y,z\nL1,0,0.01,0.02,0.03\nL1,0.5,0.011,0.02,0.035\n");
  EXPECT_TRUE(a.by_phase);
  const pom::ObservationSet b =
      pom::parseObservations(pom::formatObservations(a, pom::LengthUnit::kMillimetre));
  ASSERT_EQ(b.landmarks.size(), 1u);
  EXPECT_TRUE(b.by_phase);
  EXPECT_NEAR(b.landmarks[0].observations[1].position.z(), 0.035, 1e-12);
  EXPECT_DOUBLE_EQ(b.landmarks[0].observations[1].time, 0.5);
}

TEST(Observations, RefusalsNameTheLine) {
  const std::string head = "# units: mm\nname,time,x,y,z\n";
  EXPECT_EQ(parseError(head + "L1,0,0,0,0\nL1,0.1,nan,0,0\n"),
            "obs.csv:4: x is nan (must be finite)");
  EXPECT_EQ(parseError("# units: inch\nname,time,x,y,z\n"),
            "obs.csv:1: unknown units 'inch' (expected mm, cm or m)");
  EXPECT_EQ(parseError("name,time,x,y,z\nL1,0,0,0,0\n"),
            "obs.csv:2: missing '# units: mm' or '# units: m' before the data");
  EXPECT_EQ(parseError(head + "L1,0,0,0,0\nname,phase,x,y,z\nL1,0.5,0,0,0\n"),
            "obs.csv:4: mixed time and phase: this header says 'phase', an earlier one 'time'");
  EXPECT_EQ(parseError(head + "L1,0,0,0,0\nL2,0.5,0,0,0\n"),
            "obs.csv:4: landmark 'L2' has no observation at time 0 (the first one binds it to the "
            "model); its earliest is at 0.5");
  EXPECT_EQ(parseError(head + "L1,0,0,0\n"),
            "obs.csv:3: expected 5 fields (name, time, x, y, z), found 4");
  EXPECT_EQ(parseError(head + "L1,-1,0,0,0\n"), "obs.csv:3: time -1 s is negative");
  EXPECT_EQ(parseError(head + "L1,0,0,0,0\nL1,0,1,0,0\n"),
            "obs.csv:4: landmark 'L1' is observed twice at time 0 (also line 3)");
  EXPECT_EQ(parseError("# units: mm\nname,phase,x,y,z\nL1,1.0,0,0,0\n"),
            "obs.csv:3: phase 1 is outside [0, 1)");
  EXPECT_EQ(parseError(head + "L1,0,0,abc,0\n"), "obs.csv:3: y is not a number: 'abc'");
  EXPECT_EQ(parseError("# units: mm\nname,when,x,y,z\n"),
            "obs.csv:2: the column header must be 'name,time,x,y,z' or 'name,phase,x,y,z', not "
            "'name,when,x,y,z'");
  EXPECT_EQ(parseError(head), "obs.csv:2: no observations");
}

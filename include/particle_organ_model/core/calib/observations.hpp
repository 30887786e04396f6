/// @file observations.hpp
/// Observed landmark trajectories for calibration (docs/calibration.md): a CSV file in the
/// patient frame with a units header and the columns `name, time, x, y, z` (time [s]) or
/// `name, phase, x, y, z` (phase of the respiration cycle in [0, 1)):
///
///   # units: mm
///   name,time,x,y,z
///   L1,0,0.0,0.0,10.0
///   L1,0.2,0.1,0.0,12.5
///
/// Lines starting with '#' are comments (the `# units: mm|cm|m` line is required, before the data).
/// Each landmark needs an observation at time 0 (phase 0): that first observation binds it to the
/// model as a tracked point is bound (calibration.hpp). Positions are converted to metres here.
#pragma once

#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/common/units.hpp"

namespace particle_organ_model {
namespace core {

/// One observed position of one landmark.
struct Observation {
  double time = 0.0;             ///< [s] (time files) or phase in [0, 1) (phase files)
  Vec3 position = Vec3::Zero();  ///< [m], patient frame
  int line = 0;                  ///< line in the file (1-based), for messages
};

/// The observations of one landmark, sorted by time; the first one is at time (phase) 0.
struct LandmarkTrack {
  std::string name;
  std::vector<Observation> observations;
};

struct ObservationSet {
  std::string source = "<string>";        ///< file name used in messages
  bool by_phase = false;                  ///< the second column is `phase` (else `time`)
  LengthUnit units = LengthUnit::kMetre;  ///< the file's `# units`
  std::vector<LandmarkTrack> landmarks;   ///< in order of first appearance
  /// Number of observations after the binding ones (time > 0) over all landmarks.
  std::size_t fittedObservationCount() const;
};

/// Parse an observation CSV. `source` names it in messages ("obs.csv:7: ...").
/// @throw ParseError naming the line: a missing or unknown `# units`, a missing or wrong column
///        header, a row without 5 fields, a number that does not parse, NaN/Inf, a negative time,
///        a phase outside [0, 1), a `time` header and a `phase` header in one file ("mixed"), a
///        landmark observed twice at one time, a landmark without an observation at 0, no data.
ObservationSet parseObservations(const std::string& csv_text,
                                 const std::string& source = "<string>");

/// Read and parse an observation file. @throw Error(kFileNotFound), ParseError.
ObservationSet loadObservations(const std::string& path);

/// Write observations as CSV (the format parseObservations() reads) in `units`.
std::string formatObservations(const ObservationSet& set,
                               LengthUnit units = LengthUnit::kMillimetre);

}  // namespace core
}  // namespace particle_organ_model

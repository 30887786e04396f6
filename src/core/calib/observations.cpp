#include "particle_organ_model/core/calib/observations.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>

#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/common/format.hpp"

namespace particle_organ_model {
namespace core {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(line);
  while (std::getline(is, cur, ',')) out.push_back(trim(cur));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

}  // namespace

std::size_t ObservationSet::fittedObservationCount() const {
  std::size_t n = 0;
  for (const auto& l : landmarks) n += l.observations.size() - 1;
  return n;
}

ObservationSet parseObservations(const std::string& csv_text, const std::string& source) {
  ObservationSet set;
  set.source = source;
  bool have_units = false, have_header = false;
  std::map<std::string, std::size_t> index;
  std::istringstream is(csv_text);
  std::string raw;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw ParseError(source + ":" + std::to_string(line_no) + ": " + what);
  };
  while (std::getline(is, raw)) {
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty()) continue;
    if (line[0] == '#') {
      const std::string body = trim(line.substr(1));
      if (lower(body.substr(0, 6)) == "units:") {
        try {
          set.units = parseLengthUnit(trim(body.substr(6)));
        } catch (const InvalidArgument& e) {
          fail(e.what());
        }
        have_units = true;
      }
      continue;
    }
    const std::vector<std::string> f = splitFields(line);
    const bool is_header = f.size() >= 2 && (lower(f[0]) == "name");
    if (is_header) {
      if (f.size() != 5 || (lower(f[1]) != "time" && lower(f[1]) != "phase") ||
          lower(f[2]) != "x" || lower(f[3]) != "y" || lower(f[4]) != "z")
        fail("the column header must be 'name,time,x,y,z' or 'name,phase,x,y,z', not '" + line +
             "'");
      const bool by_phase = lower(f[1]) == "phase";
      if (have_header && by_phase != set.by_phase)
        fail("mixed time and phase: this header says '" + f[1] + "', an earlier one '" +
             (set.by_phase ? "phase" : "time") + "'");
      set.by_phase = by_phase;
      have_header = true;
      continue;
    }
    if (!have_units) fail("missing '# units: mm' or '# units: m' before the data");
    if (!have_header) fail("missing the column header 'name,time,x,y,z' (or 'name,phase,x,y,z')");
    if (f.size() != 5)
      fail("expected 5 fields (name, time, x, y, z), found " + std::to_string(f.size()));
    if (f[0].empty()) fail("empty landmark name");
    double v[4];
    const char* cols[4] = {set.by_phase ? "phase" : "time", "x", "y", "z"};
    for (int k = 0; k < 4; ++k) {
      char* end = nullptr;
      const std::string& s = f[k + 1];
      v[k] = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0') fail(std::string(cols[k]) + " is not a number: '" + s + "'");
      if (!std::isfinite(v[k])) fail(std::string(cols[k]) + " is " + s + " (must be finite)");
    }
    if (set.by_phase && !(v[0] >= 0.0 && v[0] < 1.0))
      fail("phase " + formatNumber(v[0]) + " is outside [0, 1)");
    if (!set.by_phase && v[0] < 0.0) fail("time " + formatNumber(v[0]) + " s is negative");
    auto it = index.find(f[0]);
    if (it == index.end()) {
      it = index.emplace(f[0], set.landmarks.size()).first;
      set.landmarks.push_back({f[0], {}});
    }
    LandmarkTrack& track = set.landmarks[it->second];
    for (const auto& o : track.observations) {
      if (o.time == v[0])
        fail("landmark '" + f[0] + "' is observed twice at " + (set.by_phase ? "phase " : "time ") +
             formatNumber(v[0]) + " (also line " + std::to_string(o.line) + ")");
    }
    Observation o;
    o.time = v[0];
    o.position = Vec3(v[1], v[2], v[3]) * metresPerUnit(set.units);
    o.line = line_no;
    track.observations.push_back(o);
  }
  if (set.landmarks.empty()) {
    line_no = std::max(line_no, 1);
    fail("no observations");
  }
  for (auto& l : set.landmarks) {
    std::stable_sort(l.observations.begin(), l.observations.end(),
                     [](const Observation& a, const Observation& b) { return a.time < b.time; });
    if (l.observations.front().time != 0.0) {
      line_no = l.observations.front().line;
      fail("landmark '" + l.name + "' has no observation at " +
           (set.by_phase ? "phase 0" : "time 0") +
           " (the first one binds it to the model); its earliest is at " +
           formatNumber(l.observations.front().time));
    }
  }
  return set;
}

ObservationSet loadObservations(const std::string& path) {
  const auto text = readRegularFile(path, kMaxTextFileBytes, "observation file");
  if (!text) throw Error(ErrorCode::kFileNotFound, "observation file '" + path + "' not found");
  return parseObservations(*text, path);
}

std::string formatObservations(const ObservationSet& set, LengthUnit units) {
  const double scale = 1.0 / metresPerUnit(units);
  std::string out = std::string("# units: ") + lengthUnitName(units) + "\nname," +
                    (set.by_phase ? "phase" : "time") + ",x,y,z\n";
  char buf[160];
  for (const auto& l : set.landmarks) {
    for (const auto& o : l.observations) {
      std::snprintf(buf, sizeof(buf), ",%.10g,%.10g,%.10g,%.10g\n", o.time, o.position.x() * scale,
                    o.position.y() * scale, o.position.z() * scale);
      out += l.name + buf;
    }
  }
  return out;
}

}  // namespace core
}  // namespace particle_organ_model

#include "particle_organ_model/core/recon/model_io.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <sstream>
#include <type_traits>

#include "particle_organ_model/core/common/bounded_read.hpp"

namespace particle_organ_model {
namespace core {

namespace {

constexpr char kMagic[8] = {'P', 'O', 'M', 'O', 'D', 'E', 'L', '\0'};
constexpr std::size_t kHeaderSize = 24;
constexpr std::uint64_t kMaxParticles = 50000000;
constexpr std::uint64_t kMaxMeshItems = 50000000;
constexpr std::uint32_t kMaxString = 1 << 20;

std::uint64_t fnv1a64(const char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

// ---- little-endian writer / reader (the code assumes a little-endian host, checked below)

static_assert(sizeof(double) == 8, "IEEE-754 double expected");

bool hostIsLittleEndian() {
  const std::uint32_t one = 1;
  unsigned char c;
  std::memcpy(&c, &one, 1);
  return c == 1;
}

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    const char* p = reinterpret_cast<const char*>(&v);
    buf_.append(p, sizeof(T));
  }
  void str(const std::string& s) {
    pod(static_cast<std::uint32_t>(s.size()));
    buf_.append(s);
  }
  template <class T>
  void array(const std::vector<T>& v) {
    if (!v.empty()) buf_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void vec3s(const std::vector<Vec3>& v) {
    for (const Vec3& p : v) {
      pod(p.x());
      pod(p.y());
      pod(p.z());
    }
  }
  std::string& bytes() { return buf_; }

 private:
  std::string buf_;
};

class Reader {
 public:
  Reader(const char* data, std::size_t size, std::size_t base, const std::string& name)
      : data_(data), size_(size), base_(base), name_(name) {}
  template <class T>
  T pod(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  double f64(const std::string& what, bool allow_inf = false) {
    const double v = pod<double>(what.c_str());
    if (std::isnan(v) || (!allow_inf && std::isinf(v))) {
      fail(what + " is " + (std::isnan(v) ? "NaN" : "infinite"));
    }
    return v;
  }
  std::string str(const char* what) {
    const std::uint32_t n = pod<std::uint32_t>(what);
    if (n > kMaxString)
      fail(std::string(what) + ": string length " + std::to_string(n) + " too large");
    need(n, what);
    std::string s(data_ + pos_, n);
    pos_ += n;
    return s;
  }
  template <class T>
  void array(std::vector<T>* v, std::uint64_t n, const char* what) {
    need(n * sizeof(T), what);
    v->resize(n);
    if (n) std::memcpy(v->data(), data_ + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  void vec3s(std::vector<Vec3>* v, std::uint64_t n, const char* what) {
    need(n * 24, what);
    v->resize(n);
    for (std::uint64_t i = 0; i < n; ++i) {
      double c[3];
      std::memcpy(c, data_ + pos_, 24);
      pos_ += 24;
      if (!std::isfinite(c[0]) || !std::isfinite(c[1]) || !std::isfinite(c[2])) {
        fail(std::string(what) + "[" + std::to_string(i) + "] is not finite");
      }
      (*v)[i] = Vec3(c[0], c[1], c[2]);
    }
  }
  bool atEnd() const { return pos_ == size_; }
  std::size_t remaining() const { return size_ - pos_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw ParseError(name_ + ": " + why + " (at byte " + std::to_string(base_ + pos_) + ")");
  }

 private:
  void need(std::uint64_t n, const char* what) const {
    if (n > size_ - pos_) {
      fail(std::string("truncated while reading ") + what + " (" + std::to_string(n) +
           " bytes needed, " + std::to_string(size_ - pos_) + " left)");
    }
  }
  const char* data_;
  std::size_t size_, pos_ = 0, base_;
  std::string name_;
};

// ---- named scalar fields of the options and the report

struct Field {
  const char* name;
  std::function<double(const void*)> get;
  /// Stores the value; returns an empty string, or why the value does not fit the field's type
  /// (then nothing is stored).
  std::function<std::string(void*, double)> set;
};

/// Why `v` (a double read from the file) cannot be stored in a T, or "" if it can. The check comes
/// before the cast: converting a double outside T's range (1e300 into an int) is undefined
/// behaviour, and a crafted file with a valid checksum can hold any double.
template <class T>
std::string unrepresentable(double v) {
  if constexpr (std::is_same_v<T, bool>) {
    return (v == 0.0 || v == 1.0) ? "" : "is not a boolean (0 or 1)";
  } else if constexpr (std::is_integral_v<T>) {
    // [lowest, 2^digits) are exact doubles for every integer type.
    const double lo = static_cast<double>(std::numeric_limits<T>::lowest());
    const double hi = std::ldexp(1.0, std::numeric_limits<T>::digits);
    if (!std::isfinite(v)) return "is not finite";
    if (v != std::trunc(v)) return "is not an integer";
    if (v < lo || v >= hi) {
      return "is out of range [" + std::to_string(std::numeric_limits<T>::lowest()) + ", " +
             std::to_string(std::numeric_limits<T>::max()) + "]";
    }
    return "";
  } else {
    return "";  // any double; ReconstructionOptions::validate() refuses non-finite options
  }
}

template <class S, class T>
Field field(const char* name, T S::*member) {
  return {
      name,
      [member](const void* s) { return static_cast<double>(static_cast<const S*>(s)->*member); },
      [member](void* s, double v) {
        std::string why = unrepresentable<T>(v);
        if (why.empty()) static_cast<S*>(s)->*member = static_cast<T>(v);
        return why;
      }};
}

const std::vector<Field>& optionFields() {
  using O = ReconstructionOptions;
  static const std::vector<Field> fields = {
      field("precision", &O::precision),
      field("coverage_tolerance", &O::coverage_tolerance),
      field("threads", &O::threads),
      field("max_particles", &O::max_particles),
      field("max_steps", &O::max_steps),
      field("check_plausible_size", &O::check_plausible_size),
      field("candidate_attempts", &O::candidate_attempts),
      field("candidate_shell", &O::candidate_shell),
      field("overlap_tolerance", &O::overlap_tolerance),
      field("motionless_speed", &O::motionless_speed),
      field("seed_grid_ratio", &O::seed_grid_ratio),
      field("snap_skin", &O::snap_skin),
      field("dt_safety", &O::dt_safety),
      field("damping_ratio", &O::damping_ratio),
      field("cutoff_ratio", &O::cutoff_ratio),
      field("force_cap_ratio", &O::force_cap_ratio),
      field("restitution", &O::restitution),
      field("friction", &O::friction),
      field("steps_per_round", &O::steps_per_round),
      field("equilibrium_speed", &O::equilibrium_speed),
      field("equilibrium_steps", &O::equilibrium_steps),
      field("max_relax_steps", &O::max_relax_steps),
      field("sleep_threshold", &O::sleep_threshold),
      field("coverage_samples", &O::coverage_samples),
      field("refinement_passes", &O::refinement_passes),
      field("refine_overlap_tolerance", &O::refine_overlap_tolerance),
      field("refine_threshold", &O::refine_threshold),
      field("edge_radius_ratio", &O::edge_radius_ratio),
  };
  return fields;
}

const std::vector<Field>& reportFields() {
  using Q = QualityReport;
  static const std::vector<Field> fields = {
      field("particles", &Q::particles),
      field("enclosed_volume", &Q::enclosed_volume),
      field("particle_volume", &Q::particle_volume),
      field("filled_fraction", &Q::filled_fraction),
      field("coverage_samples", &Q::coverage_samples),
      field("coverage_max", &Q::coverage_max),
      field("coverage_p95", &Q::coverage_p95),
      field("coverage_mean", &Q::coverage_mean),
      field("coverage_tolerance", &Q::coverage_tolerance),
      field("precision_met", &Q::precision_met),
      field("min_pair_ratio", &Q::min_pair_ratio),
      field("outside", &Q::outside),
      field("protruding", &Q::protruding),
      field("projected", &Q::projected),
      field("discarded", &Q::discarded),
      field("iterations", &Q::iterations),
      field("candidates", &Q::candidates),
      field("accepted", &Q::accepted),
      field("refinement_passes", &Q::refinement_passes),
      field("edge_particles", &Q::edge_particles),
      field("max_depth", &Q::max_depth),
      field("seconds", &Q::seconds),
      field("threads", &Q::threads),
  };
  return fields;
}

void writeFields(Writer* w, const std::vector<Field>& fields, const void* obj) {
  w->pod(static_cast<std::uint32_t>(fields.size()));
  for (const Field& f : fields) {
    w->str(f.name);
    w->pod(f.get(obj));
  }
}

void readFields(Reader* r, const std::vector<Field>& fields, void* obj, const char* what) {
  const std::uint32_t n = r->pod<std::uint32_t>(what);
  if (n > 1000) r->fail(std::string(what) + ": " + std::to_string(n) + " fields is too many");
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::string key = r->str(what);
    const double v = r->f64(std::string(what) + "." + key);
    const auto it =
        std::find_if(fields.begin(), fields.end(), [&](const Field& f) { return key == f.name; });
    if (it == fields.end()) r->fail(std::string(what) + ": unknown field '" + key + "'");
    const std::string why = it->set(obj, v);
    if (!why.empty()) {
      char value[32];  // shortest round-trip form: "1e+300", "2.5", "nan"
      const auto end = std::to_chars(value, value + sizeof value, v).ptr;
      r->fail(std::string(what) + "." + key + " = " + std::string(value, end) + " " + why);
    }
  }
}

std::string lowerExtension(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

std::string encodeModel(const OrganReconstruction& m) {
  if (!hostIsLittleEndian()) throw InvalidArgument("model_io: big-endian hosts are not supported");
  Writer w;
  w.str(m.source);
  w.str(lengthUnitName(m.units));
  w.pod(static_cast<std::uint32_t>(m.layers.size()));
  for (const Layer& l : m.layers) {
    w.str(l.name);
    for (double v : {l.radius, l.density, l.mass, l.band_min, l.band_max, l.lj_m, l.lj_n, l.lj_e}) {
      w.pod(v);
    }
  }
  w.pod(static_cast<std::uint64_t>(m.options.seed));
  writeFields(&w, optionFields(), &m.options);
  const ParticleSet& ps = m.particles;
  w.pod(static_cast<std::uint64_t>(ps.size()));
  w.array(ps.mass);
  w.array(ps.radius);
  w.vec3s(ps.position);
  w.vec3s(ps.velocity);
  w.vec3s(ps.force);
  w.array(ps.organ);
  w.array(ps.layer);
  w.array(ps.zone);
  w.array(ps.flags);
  w.pod(static_cast<std::uint64_t>(m.surface.vertices.size()));
  w.vec3s(m.surface.vertices);
  w.pod(static_cast<std::uint64_t>(m.surface.triangles.size()));
  for (const Triangle& t : m.surface.triangles) {
    for (Index i : t) w.pod(i);
  }
  writeFields(&w, reportFields(), &m.report);

  const std::string& payload = w.bytes();
  Writer out;
  out.bytes().append(kMagic, 8);
  out.pod(kModelFormatVersion);
  out.pod(static_cast<std::uint32_t>(0));
  out.pod(static_cast<std::uint64_t>(payload.size()));
  out.bytes().append(payload);
  out.pod(fnv1a64(payload.data(), payload.size()));
  return std::move(out.bytes());
}

OrganReconstruction decodeModel(const std::string& bytes, const std::string& name) {
  if (!hostIsLittleEndian()) throw InvalidArgument("model_io: big-endian hosts are not supported");
  if (bytes.size() < kHeaderSize + 8) {
    throw ParseError(name + ": truncated: " + std::to_string(bytes.size()) +
                     " bytes, smaller than the header");
  }
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) {
    throw ParseError(name + ": not a particle organ model (bad magic)");
  }
  Reader head(bytes.data(), kHeaderSize, 0, name);
  head.pod<std::uint64_t>("magic");
  const std::uint32_t version = head.pod<std::uint32_t>("version");
  if (version != kModelFormatVersion) {
    throw ParseError(name + ": unsupported format version " + std::to_string(version) +
                     " (this build reads version " + std::to_string(kModelFormatVersion) + ")");
  }
  head.pod<std::uint32_t>("reserved");
  const std::uint64_t length = head.pod<std::uint64_t>("payload length");
  if (length > bytes.size() - kHeaderSize - 8) {
    throw ParseError(name + ": truncated: the payload should have " + std::to_string(length) +
                     " bytes, the file has " + std::to_string(bytes.size() - kHeaderSize - 8));
  }
  if (length < bytes.size() - kHeaderSize - 8) {
    throw ParseError(name + ": " + std::to_string(bytes.size() - kHeaderSize - 8 - length) +
                     " unexpected bytes after the payload");
  }
  const char* payload = bytes.data() + kHeaderSize;
  std::uint64_t stored;
  std::memcpy(&stored, payload + length, 8);
  if (stored != fnv1a64(payload, length)) {
    throw ParseError(name + ": checksum mismatch (the file is corrupted)");
  }

  Reader r(payload, length, kHeaderSize, name);
  OrganReconstruction m;
  m.source = r.str("source");
  {
    const std::string units = r.str("units");
    try {
      m.units = parseLengthUnit(units);
    } catch (const InvalidArgument&) {
      r.fail("units '" + units + "' is not mm, cm or m");
    }
  }
  const std::uint32_t nl = r.pod<std::uint32_t>("layer count");
  if (nl == 0 || nl > 64) r.fail("layer count " + std::to_string(nl) + " out of [1, 64]");
  for (std::uint32_t k = 0; k < nl; ++k) {
    const std::string p = "layers[" + std::to_string(k) + "].";
    Layer l;
    l.name = r.str("layer name");
    l.radius = r.f64(p + "radius");
    l.density = r.f64(p + "density");
    l.mass = r.f64(p + "mass");
    l.band_min = r.f64(p + "band_min");
    l.band_max = r.f64(p + "band_max", true);
    l.lj_m = r.f64(p + "lj_m");
    l.lj_n = r.f64(p + "lj_n");
    l.lj_e = r.f64(p + "lj_e");
    m.layers.push_back(l);
  }
  try {
    validateLayers(m.layers);
  } catch (const ConfigError& e) {
    throw ParseError(name + ": invalid layers: " + e.what());
  }
  m.options.seed = r.pod<std::uint64_t>("options.seed");
  // A file written before edge particles existed has no edge_radius_ratio: it has none (1).
  m.options.edge_radius_ratio = 1.0;
  readFields(&r, optionFields(), &m.options, "options");
  m.options.layers = m.layers;
  try {
    m.options.validate();
  } catch (const ConfigError& e) {
    throw ParseError(name + ": invalid options: " + e.what());
  }

  ParticleSet& ps = m.particles;
  const std::uint64_t n = r.pod<std::uint64_t>("particle count");
  if (n > kMaxParticles) r.fail("particle count " + std::to_string(n) + " too large");
  // Each particle takes 8 + 8 + 72 + 12 + 1 = 101 bytes: refuse early rather than allocate.
  if (n * 101 > r.remaining()) r.fail("truncated: " + std::to_string(n) + " particles announced");
  r.array(&ps.mass, n, "mass");
  r.array(&ps.radius, n, "radius");
  r.vec3s(&ps.position, n, "position");
  r.vec3s(&ps.velocity, n, "velocity");
  r.vec3s(&ps.force, n, "force");
  r.array(&ps.organ, n, "organ");
  r.array(&ps.layer, n, "layer");
  r.array(&ps.zone, n, "zone");
  r.array(&ps.flags, n, "flags");
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::string p = "particle " + std::to_string(i);
    if (!std::isfinite(ps.mass[i]) || ps.mass[i] <= 0.0) r.fail(p + ": mass not finite and > 0");
    if (!std::isfinite(ps.radius[i]) || ps.radius[i] <= 0.0) {
      r.fail(p + ": radius not finite and > 0");
    }
    if (ps.layer[i] < 0 || ps.layer[i] >= static_cast<std::int32_t>(nl)) {
      r.fail(p + ": layer " + std::to_string(ps.layer[i]) + " out of range");
    }
  }
  const std::uint64_t nv = r.pod<std::uint64_t>("vertex count");
  if (nv > kMaxMeshItems || nv * 24 > r.remaining())
    r.fail("bad vertex count " + std::to_string(nv));
  r.vec3s(&m.surface.vertices, nv, "vertex");
  const std::uint64_t nf = r.pod<std::uint64_t>("triangle count");
  if (nf > kMaxMeshItems || nf * 12 > r.remaining()) {
    r.fail("bad triangle count " + std::to_string(nf));
  }
  m.surface.triangles.resize(nf);
  for (std::uint64_t f = 0; f < nf; ++f) {
    for (int c = 0; c < 3; ++c) {
      const Index i = r.pod<Index>("triangle");
      if (i < 0 || static_cast<std::uint64_t>(i) >= nv) {
        r.fail("triangle " + std::to_string(f) + " has vertex index " + std::to_string(i) +
               " out of range");
      }
      m.surface.triangles[f][c] = i;
    }
  }
  readFields(&r, reportFields(), &m.report, "report");
  if (!r.atEnd())
    r.fail(std::to_string(r.remaining()) + " unparsed bytes at the end of the payload");
  // Per-layer figures follow from the particles.
  m.report.layers.clear();
  for (const Layer& l : m.layers) {
    LayerReport lr;
    lr.name = l.name;
    lr.radius = l.radius;
    m.report.layers.push_back(lr);
  }
  for (std::uint64_t i = 0; i < n; ++i) {
    LayerReport& lr = m.report.layers[ps.layer[i]];
    lr.count++;
    lr.particle_volume += 4.0 / 3.0 * 3.14159265358979323846 * std::pow(ps.radius[i], 3);
  }
  return m;
}

void saveModel(const OrganReconstruction& model, const std::string& path) {
  writeFileAtomically(path, encodeModel(model), "model file");
}

OrganReconstruction loadModel(const std::string& path) {
  // Size bounded before reading (a device or a huge file must not exhaust memory).
  const auto bytes = readRegularFile(path, kMaxModelFileBytes, "model file");
  if (!bytes) throw Error(ErrorCode::kFileNotFound, "model file not found: " + path);
  return decodeModel(*bytes, path);
}

void exportPly(const OrganReconstruction& m, std::ostream& out) {
  const ParticleSet& ps = m.particles;
  out << "ply\nformat ascii 1.0\n"
      << "comment particle_organ_model reconstruction, SI units (metres, kilograms)\n"
      << "comment source " << m.source << "\n";
  for (std::size_t l = 0; l < m.layers.size(); ++l) {
    out << "comment layer " << l << " " << m.layers[l].name << " radius " << m.layers[l].radius
        << "\n";
  }
  out << "element vertex " << ps.size() << "\n"
      << "property double x\nproperty double y\nproperty double z\nproperty double radius\n"
      << "property int layer\nproperty int organ\nproperty int zone\nproperty double mass\n"
      << "property uchar flags\nend_header\n";
  out << std::setprecision(17);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const Vec3& p = ps.position[i];
    out << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << ps.radius[i] << ' ' << ps.layer[i] << ' '
        << ps.organ[i] << ' ' << ps.zone[i] << ' ' << ps.mass[i] << ' '
        << static_cast<int>(ps.flags[i]) << '\n';
  }
}

void exportCsv(const OrganReconstruction& m, std::ostream& out) {
  const ParticleSet& ps = m.particles;
  out << "x,y,z,radius,layer,layer_name,mass,organ,zone,flags\n";
  out << std::setprecision(17);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const Vec3& p = ps.position[i];
    const int l = ps.layer[i];
    const std::string lname =
        l >= 0 && static_cast<std::size_t>(l) < m.layers.size() ? m.layers[l].name : "";
    out << p.x() << ',' << p.y() << ',' << p.z() << ',' << ps.radius[i] << ',' << l << ',' << lname
        << ',' << ps.mass[i] << ',' << ps.organ[i] << ',' << ps.zone[i] << ','
        << static_cast<int>(ps.flags[i]) << '\n';
  }
}

void exportPly(const OrganReconstruction& model, const std::string& path) {
  std::ostringstream s;
  exportPly(model, s);
  writeFileAtomically(path, s.str(), "PLY file");
}

void exportCsv(const OrganReconstruction& model, const std::string& path) {
  std::ostringstream s;
  exportCsv(model, s);
  writeFileAtomically(path, s.str(), "CSV file");
}

void writeModelFile(const OrganReconstruction& model, const std::string& path) {
  const std::string ext = lowerExtension(path);
  if (ext == ".pom") {
    saveModel(model, path);
  } else if (ext == ".ply") {
    exportPly(model, path);
  } else if (ext == ".csv") {
    exportCsv(model, path);
  } else {
    throw InvalidArgument("output " + path + ": unknown extension '" + ext +
                          "' (expected .pom, .ply or .csv)");
  }
}

}  // namespace core
}  // namespace particle_organ_model

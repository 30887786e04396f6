/// @file node_probe.hpp
/// Helpers of the node's rostests (node_corpus_test.cpp, node_busy_test.cpp):
///  - NonFiniteWatch: subscribes to every topic the nodes under test publish (found with the
///    master's getSystemState), without knowing their types, and checks every float32/float64 of
///    every message received (walking the serialised bytes with the message definition of the
///    connection header; PointCloud2 data by its fields; diagnostic values that parse as numbers)
///    is finite;
///  - Latest<M>: the recent messages of a topic, with condition-based waiting;
///  - call(): a service call that must reach the node, through persistent connections; a lost
///    call is retried once only for read-only services (retrySafe()).
#pragma once

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <shape_msgs/Mesh.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace node_probe {

/// A message of any type, kept as its serialised bytes (what topic_tools::ShapeShifter does,
/// which Debian does not package as a development library).
struct RawMessage {
  std::string datatype;
  std::string definition;
  std::vector<std::uint8_t> bytes;
};
using RawMessageConstPtr = boost::shared_ptr<const RawMessage>;

}  // namespace node_probe

namespace ros {
namespace message_traits {
template <>
struct IsMessage<node_probe::RawMessage> : TrueType {};
template <>
struct IsMessage<const node_probe::RawMessage> : TrueType {};
template <>
struct MD5Sum<node_probe::RawMessage> {
  static const char* value() { return "*"; }
  static const char* value(const node_probe::RawMessage&) { return "*"; }
};
template <>
struct DataType<node_probe::RawMessage> {
  static const char* value() { return "*"; }
  static const char* value(const node_probe::RawMessage&) { return "*"; }
};
template <>
struct Definition<node_probe::RawMessage> {
  static const char* value() { return ""; }
  static const char* value(const node_probe::RawMessage&) { return ""; }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<node_probe::RawMessage> {
  template <typename Stream>
  static void read(Stream& stream, node_probe::RawMessage& m) {
    m.bytes.assign(stream.getData(), stream.getData() + stream.getLength());
  }
  template <typename Stream>
  static void write(Stream& stream, const node_probe::RawMessage& m) {
    std::memcpy(stream.advance(static_cast<std::uint32_t>(m.bytes.size())), m.bytes.data(),
                m.bytes.size());
  }
  static std::uint32_t serializedLength(const node_probe::RawMessage& m) {
    return static_cast<std::uint32_t>(m.bytes.size());
  }
};
template <>
struct PreDeserialize<node_probe::RawMessage> {
  static void notify(const PreDeserializeParams<node_probe::RawMessage>& params) {
    // find(), not operator[]: the header map is shared with the other subscribers of the
    // connection, which may read it concurrently.
    const auto& h = *params.connection_header;
    const auto type = h.find("type");
    const auto definition = h.find("message_definition");
    if (type != h.end()) params.message->datatype = type->second;
    if (definition != h.end()) params.message->definition = definition->second;
  }
};
}  // namespace serialization
}  // namespace ros

namespace node_probe {

/// Walks serialised ROS 1 messages with their definition text (gendeps --cat format: the type's
/// fields, then "MSG: pkg/Type" sections of the nested types) and reports every non-finite float.
/// The definition is compiled once into resolved fields (primitive sizes, nested types by index,
/// and a flat layout for types made only of fixed-size primitives, such as geometry_msgs/Point),
/// and the path of a value ("pkg/Type.field[i].x") is written only for a value that is reported,
/// so that the nodes' large messages (surfaces and markers of tens of thousands of points) are
/// checked at the rate they are published, also under the sanitizers.
class FloatChecker {
 public:
  /// @param datatype "pkg/Type"; @param definition the connection header's message_definition
  FloatChecker(const std::string& datatype, const std::string& definition) : top_name_(datatype) {
    std::map<std::string, std::vector<RawField>> raw;
    std::vector<std::string> order;
    std::string current = datatype;
    order.push_back(current);
    std::istringstream in(definition);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("===", 0) == 0) continue;
      if (line.rfind("MSG: ", 0) == 0) {
        current = trim(line.substr(5));
        order.push_back(current);
        continue;
      }
      const std::size_t hash = line.find('#');
      if (hash != std::string::npos) line = line.substr(0, hash);
      line = trim(line);
      if (line.empty() || line.find('=') != std::string::npos) continue;  // constants
      std::istringstream ls(line);
      RawField f;
      ls >> f.type >> f.name;
      const std::size_t br = f.type.find('[');
      if (br != std::string::npos) {
        const std::string n = f.type.substr(br + 1, f.type.size() - br - 2);
        f.count = n.empty() ? -1 : std::atoi(n.c_str());
        f.type = f.type.substr(0, br);
      }
      if (primitiveSize(f.type) < 0 && f.type.find('/') == std::string::npos) {
        f.type = f.type == "Header" ? "std_msgs/Header"
                                    : current.substr(0, current.find('/')) + "/" + f.type;
      }
      raw[current].push_back(f);
    }
    // Types by index (the top type is 0; a type without fields, such as std_msgs/Empty, is
    // defined too); a field of a type the definition lacks is reported when a message reaches it.
    std::map<std::string, int> index;
    for (const auto& name : order) {
      if (index.count(name)) continue;
      index[name] = static_cast<int>(types_.size());
      types_.push_back(Type{name, {}, -1, {}});
    }
    for (auto& t : types_) {
      for (const RawField& rf : raw[t.name]) {
        Field f;
        f.name = rf.name;
        f.count = rf.count;
        f.size = primitiveSize(rf.type);
        if (rf.type == "float32")
          f.kind = Kind::kFloat32;
        else if (rf.type == "float64")
          f.kind = Kind::kFloat64;
        else if (rf.type == "string")
          f.kind = t.name == "diagnostic_msgs/KeyValue" && rf.name == "value" ? Kind::kNumberString
                                                                              : Kind::kString;
        else if (f.size > 0)
          f.kind = Kind::kOther;
        else {
          f.kind = Kind::kNested;
          const auto it = index.find(rf.type);
          f.nested = it == index.end() ? -1 : it->second;
          f.nested_name = rf.type;
        }
        t.fields.push_back(f);
      }
    }
    for (std::size_t i = 0; i < types_.size(); ++i) flatten(static_cast<int>(i));
  }

  FloatChecker(const FloatChecker&) = delete;  // the fields point into types_
  FloatChecker& operator=(const FloatChecker&) = delete;

  /// Appends "path = value" for every non-finite float (and every number in a diagnostic value)
  /// of the message to `bad`. @return false when the bytes do not match the definition.
  bool check(const std::vector<std::uint8_t>& bytes, std::vector<std::string>* bad) const {
    Cursor c{bytes.data(), bytes.data() + bytes.size(), {}, bad};
    if (!walk(top_, &c)) return false;
    if (top_name_ == "sensor_msgs/PointCloud2") checkCloud(bytes, bad);
    return c.p == c.end;
  }

 private:
  enum class Kind { kFloat32, kFloat64, kOther, kString, kNumberString, kNested };
  struct RawField {
    std::string type, name;
    int count = 0;
  };
  struct Field {
    std::string name;
    Kind kind = Kind::kOther;
    int size = 0;     ///< bytes of a fixed-size primitive; 0 for strings; -1 for nested types
    int count = 0;    ///< 0: scalar, -1: variable-length array, n: fixed array
    int nested = -1;  ///< index in types_ of a nested type (-1: undefined)
    std::string nested_name;
  };
  /// A float of a flat type: its byte offset and field name.
  struct FlatFloat {
    int offset;
    bool is64;
    const std::string* name;
  };
  struct Type {
    std::string name;
    std::vector<Field> fields;
    int flat_size;                  ///< bytes, when every field is a fixed-size primitive; else -1
    std::vector<FlatFloat> floats;  ///< the floats of a flat type
  };
  /// Where the walk is, and the path to it as (field, index) frames (index -1: no subscript).
  struct Cursor {
    const std::uint8_t* p;
    const std::uint8_t* end;
    std::vector<std::pair<const std::string*, long>> frames;
    std::vector<std::string>* bad;
  };

  void flatten(int ti) {
    Type& t = types_[static_cast<std::size_t>(ti)];
    int offset = 0;
    for (const Field& f : t.fields) {
      if (f.count != 0 || f.size <= 0) {
        t.flat_size = -1;
        t.floats.clear();
        return;
      }
      if (f.kind == Kind::kFloat32 || f.kind == Kind::kFloat64)
        t.floats.push_back(FlatFloat{offset, f.kind == Kind::kFloat64, &f.name});
      offset += f.size;
    }
    t.flat_size = offset;
  }

  std::string path(const Cursor& c) const {
    std::string s = top_name_;
    for (const auto& fr : c.frames) {
      if (fr.first) s += "." + *fr.first;
      if (fr.second >= 0) s += "[" + std::to_string(fr.second) + "]";
    }
    return s;
  }

  static std::string trim(const std::string& s) {
    const std::size_t a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) return "";
    return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
  }
  static int primitiveSize(const std::string& t) {
    static const std::map<std::string, int> sizes = {
        {"bool", 1},    {"int8", 1},  {"uint8", 1},    {"byte", 1},    {"char", 1},  {"int16", 2},
        {"uint16", 2},  {"int32", 4}, {"uint32", 4},   {"float32", 4}, {"int64", 8}, {"uint64", 8},
        {"float64", 8}, {"time", 8},  {"duration", 8}, {"string", 0}};
    const auto it = sizes.find(t);
    return it == sizes.end() ? -1 : it->second;
  }

  /// Checks one float at `at`; the caller's frames name it.
  void checkFloat(const std::uint8_t* at, bool is64, Cursor* c) const {
    if (is64) {
      double d;
      std::memcpy(&d, at, 8);
      if (!std::isfinite(d)) c->bad->push_back(path(*c) + " = " + std::to_string(d));
    } else {
      float f;
      std::memcpy(&f, at, 4);
      if (!std::isfinite(f)) c->bad->push_back(path(*c) + " = " + std::to_string(f));
    }
  }

  /// One value of field f (an element of it, for arrays), its frames already pushed.
  bool walkOne(const Field& f, Cursor* c) const {
    switch (f.kind) {
      case Kind::kNested:
        if (f.nested < 0) {
          c->bad->push_back(path(*c) + ": no definition of type " + f.nested_name);
          return false;
        }
        return walk(f.nested, c);
      case Kind::kString:
      case Kind::kNumberString: {
        if (c->end - c->p < 4) return false;
        std::uint32_t n = 0;
        std::memcpy(&n, c->p, 4);
        c->p += 4;
        if (static_cast<std::size_t>(c->end - c->p) < n) return false;
        if (f.kind == Kind::kNumberString) {
          const std::string v(reinterpret_cast<const char*>(c->p), n);
          char* stop = nullptr;
          const double d = std::strtod(v.c_str(), &stop);
          if (!v.empty() && stop && *stop == '\0' && !std::isfinite(d))
            c->bad->push_back(path(*c) + " = '" + v + "'");
        }
        c->p += n;
        return true;
      }
      default:
        if (c->end - c->p < f.size) return false;
        if (f.kind != Kind::kOther) checkFloat(c->p, f.kind == Kind::kFloat64, c);
        c->p += f.size;
        return true;
    }
  }

  /// An array of n elements of a flat type: the floats at their offsets, no recursion.
  bool walkFlatArray(const Type& t, std::uint32_t n, Cursor* c) const {
    const std::uint64_t bytes =
        static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(t.flat_size);
    if (static_cast<std::uint64_t>(c->end - c->p) < bytes) return false;
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint8_t* e = c->p + static_cast<std::size_t>(i) * t.flat_size;
      for (const FlatFloat& ff : t.floats) {
        const bool finite = [&] {
          if (ff.is64) {
            double d;
            std::memcpy(&d, e + ff.offset, 8);
            return std::isfinite(d);
          }
          float f;
          std::memcpy(&f, e + ff.offset, 4);
          return std::isfinite(f);
        }();
        if (finite) continue;
        c->frames.back().second = i;
        c->frames.push_back({ff.name, -1});
        checkFloat(e + ff.offset, ff.is64, c);
        c->frames.pop_back();
      }
    }
    c->p += bytes;
    return true;
  }

  bool walk(int ti, Cursor* c) const {
    const Type& t = types_[static_cast<std::size_t>(ti)];
    for (const Field& f : t.fields) {
      c->frames.push_back({&f.name, -1});
      bool ok = true;
      if (f.count == 0) {
        ok = walkOne(f, c);
      } else {
        std::uint32_t n = static_cast<std::uint32_t>(f.count);
        if (f.count < 0) {
          if (c->end - c->p < 4) return false;
          std::memcpy(&n, c->p, 4);
          c->p += 4;
        }
        if (f.size > 0 && f.kind == Kind::kOther) {  // integer arrays: skipped
          if (static_cast<std::uint64_t>(c->end - c->p) < static_cast<std::uint64_t>(n) * f.size)
            return false;
          c->p += static_cast<std::size_t>(n) * f.size;
        } else if (f.kind == Kind::kNested && f.nested >= 0 &&
                   types_[static_cast<std::size_t>(f.nested)].flat_size > 0) {
          ok = walkFlatArray(types_[static_cast<std::size_t>(f.nested)], n, c);
        } else {
          for (std::uint32_t i = 0; i < n && ok; ++i) {
            c->frames.back().second = i;
            ok = walkOne(f, c);
          }
        }
      }
      c->frames.pop_back();
      if (!ok) return false;
    }
    return true;
  }

  static void checkCloud(const std::vector<std::uint8_t>& bytes, std::vector<std::string>* bad) {
    sensor_msgs::PointCloud2 cloud;
    ros::serialization::IStream in(const_cast<std::uint8_t*>(bytes.data()),
                                   static_cast<std::uint32_t>(bytes.size()));
    ros::serialization::deserialize(in, cloud);
    const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
    for (const auto& f : cloud.fields) {
      if (f.datatype != sensor_msgs::PointField::FLOAT32 &&
          f.datatype != sensor_msgs::PointField::FLOAT64)
        continue;
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t at = i * cloud.point_step + f.offset;
        const std::size_t need = f.datatype == sensor_msgs::PointField::FLOAT32 ? 4 : 8;
        if (at + need > cloud.data.size()) {
          bad->push_back("data shorter than width x point_step");
          break;
        }
        double v = 0.0;
        if (f.datatype == sensor_msgs::PointField::FLOAT32) {
          float x;
          std::memcpy(&x, &cloud.data[at], 4);
          v = x;
        } else {
          std::memcpy(&v, &cloud.data[at], 8);
        }
        if (!std::isfinite(v)) {
          bad->push_back("data point " + std::to_string(i) + " field " + f.name + " = " +
                         std::to_string(v));
        }
      }
    }
  }

  std::string top_name_;
  int top_ = 0;  ///< the message's own type
  std::vector<Type> types_;
};

/// Checks every message the given nodes publish (every topic they advertise at construction).
class NonFiniteWatch {
 public:
  NonFiniteWatch(ros::NodeHandle& nh, const std::vector<std::string>& node_names) {
    XmlRpc::XmlRpcValue args, result, payload;
    args[0] = ros::this_node::getName();
    if (!ros::master::execute("getSystemState", args, result, payload, true)) {
      ADD_FAILURE() << "getSystemState failed";
      return;
    }
    std::set<std::string> topics;
    for (int i = 0; i < payload[0].size(); ++i) {
      const std::string topic = payload[0][i][0];
      for (int j = 0; j < payload[0][i][1].size(); ++j) {
        const std::string node = payload[0][i][1][j];
        for (const auto& n : node_names)
          if (node == n) topics.insert(topic);
      }
    }
    for (const auto& t : topics) {
      subs_.push_back(nh.subscribe<RawMessage>(
          t, 100, [this, t](const RawMessageConstPtr& m) { onMessage(t, *m); }));
    }
    topics_ = topics;
  }
  /// Unsubscribes first: a callback must not run on members already destroyed.
  ~NonFiniteWatch() {
    for (auto& s : subs_) s.shutdown();
  }
  NonFiniteWatch(const NonFiniteWatch&) = delete;
  NonFiniteWatch& operator=(const NonFiniteWatch&) = delete;

  const std::set<std::string>& topics() const { return topics_; }

  /// Messages checked per topic.
  std::map<std::string, std::size_t> counts() {
    std::lock_guard<std::mutex> lock(mutex_);
    return counts_;
  }
  /// Every non-finite value seen so far ("topic: path = value").
  std::vector<std::string> violations() {
    std::lock_guard<std::mutex> lock(mutex_);
    return bad_;
  }

 private:
  void onMessage(const std::string& topic, const RawMessage& m) {
    std::vector<std::string> bad;
    std::shared_ptr<FloatChecker> checker;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& c = checkers_[topic + " " + m.datatype];
      if (!c) c = std::make_shared<FloatChecker>(m.datatype, m.definition);
      checker = c;
    }
    const bool ok = checker->check(m.bytes, &bad);
    std::lock_guard<std::mutex> lock(mutex_);
    ++counts_[topic];
    if (!ok) bad_.push_back(topic + ": message does not match its definition (" + m.datatype + ")");
    for (const auto& b : bad) {
      if (bad_.size() < 200) bad_.push_back(topic + ": " + b);
    }
  }

  std::vector<ros::Subscriber> subs_;
  std::set<std::string> topics_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<FloatChecker>> checkers_;
  std::map<std::string, std::size_t> counts_;
  std::vector<std::string> bad_;
};

inline ros::Time stampOf(const visualization_msgs::MarkerArray& m) {
  return m.markers.empty() ? ros::Time(0) : m.markers.back().header.stamp;
}
template <typename M>
ros::Time stampOf(const M& m) {
  return m.header.stamp;
}

/// The recent messages of a topic (the last 64), with condition-based waiting.
template <typename M>
class Latest {
 public:
  Latest(ros::NodeHandle& nh, const std::string& topic) {
    sub_ = nh.subscribe<M>(topic, 8, [this](const typename M::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      history_.push_back(m);
      ++received_;
      if (history_.size() > 64) history_.pop_front();
    });
  }
  /// Unsubscribes first (the callback uses the members below).
  ~Latest() { sub_.shutdown(); }
  Latest(const Latest&) = delete;
  Latest& operator=(const Latest&) = delete;

  typename M::ConstPtr get() {
    std::lock_guard<std::mutex> lock(mutex_);
    return history_.empty() ? nullptr : history_.back();
  }
  std::size_t received() {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  /// Waits for a message stamped after `after` that satisfies `pred` (the oldest such one among
  /// those received); null on timeout.
  typename M::ConstPtr waitFor(const ros::Time& after, double timeout_s,
                               std::function<bool(const M&)> pred = {}) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s);
    while (ros::ok() && ros::WallTime::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (const auto& m : history_) {
          if (stampOf(*m) > after && (!pred || pred(*m))) return m;
        }
      }
      ros::WallDuration(0.01).sleep();  // polling for a condition, bounded by the deadline
    }
    return nullptr;
  }
  /// Every message received after the `skip` first ones that are still in the history.
  std::vector<typename M::ConstPtr> since(std::size_t skip) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<typename M::ConstPtr> out;
    const std::size_t first = received_ - history_.size();
    for (std::size_t i = 0; i < history_.size(); ++i) {
      if (first + i >= skip) out.push_back(history_[i]);
    }
    return out;
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::deque<typename M::ConstPtr> history_;
  std::size_t received_ = 0;
};

/// The services whose call may be sent a second time when the first was lost on a broken
/// connection: those whose request changes nothing in the node and that never answer BUSY.
/// Every other service changes the node's state (reconstruct, load_model, set_respiration,
/// add_particles, cancel_reconstruction, ...), or writes a file (save_model), or answers BUSY
/// while a first request still runs (compute_motion_envelope). The node may have run a lost
/// request, so a second one could run it twice: a reconstruct run twice makes the first result
/// the "previous model" that a cancel or a rollback returns to, and the second would answer BUSY
/// while the first still fills. A lost call of those is reported, not repeated.
inline bool retrySafe(const std::string& service) { return service == "get_model_info"; }

namespace detail {

/// Persistent clients (one TCP connection each, the master asked once when it is made) by service
/// name and type, each lent to one call at a time: calls from several threads to one service
/// still reach the node at once (node_busy_test's second reconstruct must be answered BUSY while
/// the first is held; on one persistent connection roscpp would queue it behind the first).
/// Destroyed after main, whose ros::shutdown() (every test of these calls it) has closed their
/// connections by then.
class ClientPool {
 public:
  static ClientPool& instance() {
    static ClientPool pool;
    return pool;
  }
  /// An idle client of `key` that is still connected, or an empty one.
  ros::ServiceClient take(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& idle = idle_[key];
    while (!idle.empty()) {
      ros::ServiceClient c = idle.back();
      idle.pop_back();
      if (c.isValid()) return c;  // else its connection dropped while idle: nothing was sent
    }
    return ros::ServiceClient();
  }
  /// Back for the next call, unless its connection is gone.
  void give(const std::string& key, const ros::ServiceClient& c) {
    if (!c.isValid()) return;
    std::lock_guard<std::mutex> lock(mutex_);
    idle_[key].push_back(c);
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::vector<ros::ServiceClient>> idle_;
};

}  // namespace detail

/// How long a new client waits for the service to be advertised [s].
constexpr double kServiceWaitSeconds = 60.0;

/// Calls service `name` of `node` ("/organ_model") through a persistent connection kept for the
/// next calls (ros::service::call makes a new connection and a master lookup per call, and under
/// load lost the answer of a request the node had run: docs/reliability.md, "Load"). The call
/// must reach the node and be answered; otherwise a failure names the service and what failed:
///  - the service was not advertised within kServiceWaitSeconds;
///  - the connection was lost (or could not be made) before the answer arrived: the node may
///    have run the request. Sent once more on a new connection only when retrySafe(name);
///  - the connection stayed up but the call failed: the node's service answered with an error
///    instead of a response (its callback returned false or threw; the node's callbacks answer
///    every outcome as {code, message}), or its answer did not deserialize. Never retried.
/// @return `srv` with the node's response (the default response when the call failed)
template <typename S>
S call(const std::string& node, const std::string& name, S srv = S()) {
  const std::string full = node + "/" + name;
  const std::string key = full + " " + ros::service_traits::md5sum<S>();
  detail::ClientPool& pool = detail::ClientPool::instance();
  std::string first_loss;  // how the first attempt was lost, when this is the retry
  for (int attempt = 1; attempt <= 2; ++attempt) {
    const std::string prefix =
        full + ": " +
        (attempt == 1 ? "" : "after " + first_loss + ", a retry (read-only service): ");
    ros::ServiceClient client = pool.take(key);
    const bool fresh = !client.isValid();
    if (fresh) {
      // As ros::service::call makes its client: no NodeHandle, whose last copy would shut down a
      // node it started.
      client = ros::service::createClient<S>(full, true);
      if (!client.waitForExistence(ros::Duration(kServiceWaitSeconds))) {
        ADD_FAILURE() << prefix << "not advertised within " << kServiceWaitSeconds
                      << " s: the call was not sent";
        return srv;
      }
    }
    if (client.call(srv)) {
      pool.give(key, client);
      if (attempt > 1) std::cerr << "node_probe::call: " << prefix << "answered\n";
      return srv;
    }
    if (client.isValid()) {  // still connected after the call: the node answered, with an error
      pool.give(key, client);
      ADD_FAILURE() << prefix
                    << "the node answered with an error instead of a response (its service "
                       "callback returned false or threw), or its response did not "
                       "deserialize; not retried";
      return srv;
    }
    const std::string loss =
        fresh ? "the connection could not be made or was lost before the node's answer (a new "
                "connection; the node may have run the request)"
              : "the connection was lost before the node's answer (a connection that had "
                "answered before; the node may have run the request)";
    if (attempt > 1 || !retrySafe(name)) {
      ADD_FAILURE() << prefix << loss
                    << (attempt > 1 ? std::string()
                                    : "; not retried: ~" + name +
                                          " is not a read-only service (node_probe::retrySafe)");
      return srv;
    }
    first_loss = loss;
  }
  return srv;
}

/// FNV-1a of bytes (a checksum of the published particle cloud).
inline std::uint64_t fnv1a(const std::vector<std::uint8_t>& b) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::uint8_t c : b) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

/// An icosphere of radius r [m] centred at c as a mesh message (level 2: 320 triangles),
/// outward oriented: the good boundary the node tests send.
inline shape_msgs::Mesh icosphere(double r, const Eigen::Vector3d& c, int levels = 2) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> g;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c2 = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c2});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c2, b});
      g.push_back({a, b, c2});
    }
    f = g;
  }
  shape_msgs::Mesh m;
  for (const auto& p : v) {
    geometry_msgs::Point q;
    q.x = c.x() + r * p.x();
    q.y = c.y() + r * p.y();
    q.z = c.z() + r * p.z();
    m.vertices.push_back(q);
  }
  for (const auto& tri : f) {
    shape_msgs::MeshTriangle mt;
    mt.vertex_indices = {static_cast<uint32_t>(tri[0]), static_cast<uint32_t>(tri[1]),
                         static_cast<uint32_t>(tri[2])};
    m.triangles.push_back(mt);
  }
  return m;
}

}  // namespace node_probe

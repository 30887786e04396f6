/// @file json_writer.hpp
/// A tiny streaming JSON writer (no dependency), for machine-readable tool output.
///
///   JsonWriter w;
///   w.beginObject().field("vertices", 12).field("closed", true);
///   w.key("bbox_min_m").value(Vec3(0, 0, 0));
///   w.endObject();
///   std::string text = w.str();   // {"vertices":12,"closed":true,"bbox_min_m":[0,0,0]}
///
/// Doubles are written with 17 significant digits (round-trip exact); NaN and Inf, which JSON
/// cannot represent, are written as null. Strings are escaped per RFC 8259 (UTF-8 passes through).
/// Misuse (a value without a key inside an object, unbalanced end) throws InvalidArgument.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class JsonWriter {
 public:
  /// @param indent  0: one line; n > 0: pretty-printed with n spaces per level
  explicit JsonWriter(int indent = 0) : indent_(indent) {}

  JsonWriter& beginObject() { return open('{', true); }
  JsonWriter& endObject() { return close('}', true); }
  JsonWriter& beginArray() { return open('[', false); }
  JsonWriter& endArray() { return close(']', false); }

  /// The key of the next value (inside an object only).
  JsonWriter& key(const std::string& k) {
    if (stack_.empty() || !stack_.back().object || have_key_) {
      throw InvalidArgument("JsonWriter: key '" + k + "' outside an object or after another key");
    }
    separator();
    writeString(k);
    out_ += indent_ > 0 ? ": " : ":";
    have_key_ = true;
    return *this;
  }

  JsonWriter& value(const std::string& s) { return raw(quoted(s)); }
  JsonWriter& value(const char* s) { return value(std::string(s ? s : "")); }
  JsonWriter& value(bool b) { return raw(b ? "true" : "false"); }
  JsonWriter& value(double d) {
    if (!std::isfinite(d)) return raw("null");
    char buf[40];
    std::snprintf(buf, sizeof(buf), "%.17g", d);
    return raw(buf);
  }
  JsonWriter& value(float d) { return value(static_cast<double>(d)); }
  JsonWriter& value(int v) { return raw(std::to_string(v)); }
  JsonWriter& value(long v) { return raw(std::to_string(v)); }
  JsonWriter& value(long long v) { return raw(std::to_string(v)); }
  JsonWriter& value(unsigned v) { return raw(std::to_string(v)); }
  JsonWriter& value(unsigned long v) { return raw(std::to_string(v)); }
  JsonWriter& value(unsigned long long v) { return raw(std::to_string(v)); }
  /// A 3-vector as [x, y, z].
  JsonWriter& value(const Vec3& v) {
    beginArray();
    for (int i = 0; i < 3; ++i) value(v[i]);
    return endArray();
  }
  /// An array of strings.
  JsonWriter& value(const std::vector<std::string>& list) {
    beginArray();
    for (const auto& s : list) value(s);
    return endArray();
  }
  JsonWriter& null() { return raw("null"); }

  /// key(k).value(v)
  template <typename T>
  JsonWriter& field(const std::string& k, const T& v) {
    key(k);
    return value(v);
  }

  /// The document; throws InvalidArgument when an object or array is still open.
  std::string str() const {
    if (!stack_.empty()) throw InvalidArgument("JsonWriter: unclosed object or array");
    return out_;
  }

  /// `s` as a quoted, escaped JSON string.
  static std::string quoted(const std::string& s) {
    std::string o;
    o.reserve(s.size() + 2);
    o += '"';
    for (unsigned char c : s) {
      switch (c) {
        case '"':
          o += "\\\"";
          break;
        case '\\':
          o += "\\\\";
          break;
        case '\n':
          o += "\\n";
          break;
        case '\r':
          o += "\\r";
          break;
        case '\t':
          o += "\\t";
          break;
        case '\b':
          o += "\\b";
          break;
        case '\f':
          o += "\\f";
          break;
        default:
          if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof(buf), "\\u%04x", c);
            o += buf;
          } else {
            o += static_cast<char>(c);
          }
      }
    }
    o += '"';
    return o;
  }

 private:
  struct Level {
    bool object;
    int count;
  };

  void newline(std::size_t depth) {
    if (indent_ <= 0) return;
    out_ += '\n';
    out_.append(depth * static_cast<std::size_t>(indent_), ' ');
  }
  void separator() {
    if (stack_.empty()) return;
    if (stack_.back().count++ > 0) out_ += ',';
    newline(stack_.size());
  }
  // Before a value: check the context and write the separator unless a key did.
  void beforeValue() {
    if (stack_.empty()) {
      if (done_) throw InvalidArgument("JsonWriter: a second top-level value");
      return;
    }
    if (stack_.back().object) {
      if (!have_key_) throw InvalidArgument("JsonWriter: a value inside an object needs a key");
      have_key_ = false;
    } else {
      separator();
    }
  }
  JsonWriter& raw(const std::string& text) {
    beforeValue();
    out_ += text;
    if (stack_.empty()) done_ = true;
    return *this;
  }
  JsonWriter& open(char c, bool object) {
    beforeValue();
    out_ += c;
    stack_.push_back(Level{object, 0});
    return *this;
  }
  JsonWriter& close(char c, bool object) {
    if (stack_.empty() || stack_.back().object != object || have_key_) {
      throw InvalidArgument(std::string("JsonWriter: unbalanced '") + c + "'");
    }
    const bool had = stack_.back().count > 0;
    stack_.pop_back();
    if (had) newline(stack_.size());
    out_ += c;
    if (stack_.empty()) done_ = true;
    return *this;
  }
  void writeString(const std::string& s) { out_ += quoted(s); }

  int indent_;
  std::string out_;
  std::vector<Level> stack_;
  bool have_key_ = false;
  bool done_ = false;
};

}  // namespace core
}  // namespace particle_organ_model

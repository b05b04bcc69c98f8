// A small JSON writer for the host tools' summaries (summary.json of `ccge train`, the output
// of `ccge eval`), and printf-style string formatting.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <string>

namespace ccge::host {

// printf into a std::string (at most 511 characters).
inline std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
inline std::string format(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  return buf;
}

inline std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  return format("%.9g", v);
}

// A small JSON writer: objects and scalars, two-space indentation.
class Json {
 public:
  Json() { out_ = "{"; }
  void key(const std::string& k) {
    out_ += first_ ? "\n" : ",\n";
    first_ = false;
    out_.append(static_cast<std::size_t>(2 * depth_), ' ');
    out_ += quote(k);
    out_ += ": ";
  }
  void num(const std::string& k, double v) {
    key(k);
    out_ += number(v);
  }
  // Floats (the learner's configuration): the shortest decimal that reads back exactly.
  void flt(const std::string& k, float v) {
    key(k);
    if (!std::isfinite(v)) {
      out_ += "null";
      return;
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out_.append(buf, r.ptr);
  }
  void integer(const std::string& k, long long v) {
    key(k);
    out_ += std::to_string(v);
  }
  void uinteger(const std::string& k, unsigned long long v) {
    key(k);
    out_ += std::to_string(v);
  }
  void boolean(const std::string& k, bool v) {
    key(k);
    out_ += v ? "true" : "false";
  }
  void str(const std::string& k, const std::string& v) {
    key(k);
    out_ += quote(v);
  }
  void null(const std::string& k) {
    key(k);
    out_ += "null";
  }
  void begin(const std::string& k) {
    key(k);
    out_ += "{";
    ++depth_;
    first_ = true;
  }
  void end() {
    --depth_;
    out_ += '\n';
    out_.append(static_cast<std::size_t>(2 * depth_), ' ');
    out_ += '}';
    first_ = false;
  }
  std::string done() { return out_ + "\n}\n"; }

 private:
  static std::string quote(const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') {
        q += '\\';
        q += c;
      } else if (static_cast<unsigned char>(c) < 0x20) {
        q += format("\\u%04x", static_cast<unsigned>(c));
      } else {
        q += c;
      }
    }
    return q + "\"";
  }
  std::string out_;
  int depth_ = 1;
  bool first_ = true;
};

}  // namespace ccge::host

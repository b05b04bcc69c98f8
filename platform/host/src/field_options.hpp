// Command-line options from the field lists of settings structs (ccge/fields.hpp): one option
// per field, its flag the field's name with '-' for '_' (actor_lr: --actor-lr; a flag whose
// default is on is turned off by --no-<name>). Values are taken as text and read strictly
// after parsing: an empty value, trailing characters, NaN or infinity, a fraction for an
// integer, a sign or overflow for a seed, and anything outside the field's range are refused
// with the flag's name and the range in the message.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "ccge/fields.hpp"

namespace ccge::host {

// "actor_lr" -> "--actor-lr".
std::string flag_of(const char* field_name);

// Strict readers: false (value untouched) unless the whole text is a value of the type.
bool read_real(const std::string& text, double& value) noexcept;  // finite, decimal or exponent
bool read_integer(const std::string& text, std::int64_t& value) noexcept;
bool read_unsigned(const std::string& text, std::uint64_t& value) noexcept;  // no sign

// "[0, 1)", "(0, 1]", "[1, 1000]".
template <typename T>
std::string interval_text(const Number<T>& f);

// What is wrong with `text` as a value of the field, or "" when it is a valid one (written to
// the field then).
template <typename T>
std::string assign_number(const Number<T>& f, const std::string& text);

class FieldOptions {
 public:
  explicit FieldOptions(CLI::App& command) : command_(command) {}

  // One option per field of s, except the fields named in `skip` (they are set otherwise).
  template <typename S>
  void add(S& s, std::initializer_list<const char*> skip = {});

  // Reads every option that was given into its field. Returns "" or the first problem, e.g.
  // "--lambda '': a number is required" or "--gamma 1.5: must be in [0, 1)".
  std::string apply() const;

  // Whether the field's option was given on the command line.
  bool given(const std::string& field_name) const;
  // The flags that were given, for checks such as "only --steps with --resume".
  std::vector<std::string> given_flags() const;

  // Sets the field to `value` unless its option was given (per-task defaults).
  bool set_default(const std::string& field_name, double value) const;

 private:
  struct Entry {
    std::string field, flag;
    std::string text;
    bool flag_seen = false;
    CLI::Option* option = nullptr;
    std::function<std::string(const std::string&)> assign;  // text -> "" or the problem
    std::function<void(double)> set;                        // a default's value
  };
  Entry& entry(const char* field, const std::string& flag);

  CLI::App& command_;
  std::vector<std::unique_ptr<Entry>> entries_;
};

// ------------------------------------------------------------------------------------------

template <typename T>
std::string interval_text(const Number<T>& f) {
  auto number = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return std::string(buf);
  };
  return std::string(f.min_open ? "(" : "[") + number(static_cast<double>(f.min)) + ", " +
         number(static_cast<double>(f.max)) + (f.max_open ? ")" : "]");
}

template <typename T>
std::string assign_number(const Number<T>& f, const std::string& text) {
  using V = typename Number<T>::Value;
  if (text.empty()) return "a number is required";
  if constexpr (std::is_floating_point_v<V>) {
    double v = 0.0;
    if (!read_real(text, v)) return "not a finite number";
    const V narrowed = static_cast<V>(v);
    if (!f.valid(narrowed)) return "must be in " + interval_text(f);
    f.value = narrowed;
  } else {
    std::int64_t v = 0;
    if (!read_integer(text, v)) return "not an integer";
    if (v < static_cast<std::int64_t>(f.min) || v > static_cast<std::int64_t>(f.max) ||
        !f.valid(static_cast<V>(v)))
      return "must be in " + interval_text(f);
    f.value = static_cast<V>(v);
  }
  return {};
}

template <typename S>
void FieldOptions::add(S& s, std::initializer_list<const char*> skip) {
  for_each_field(s, [&](auto field) {
    for (const char* name : skip)
      if (std::string(name) == field.name) return;
    using D = decltype(field);
    const std::string flag = flag_of(field.name);
    if constexpr (requires { field.min; }) {  // Number
      Entry& e = entry(field.name, flag);
      e.assign = [field](const std::string& text) { return assign_number(field, text); };
      e.set = [field](double v) { field.value = static_cast<typename D::Value>(v); };
      e.option = command_.add_option(flag, e.text, field.help)
                     ->default_str(std::to_string(field.value))
                     ->type_name(std::is_floating_point_v<typename D::Value> ? "REAL" : "INT");
      if constexpr (std::is_floating_point_v<typename D::Value>) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", static_cast<double>(field.value));
        e.option->default_str(buf);
      }
    } else if constexpr (requires { field.names; }) {  // Choice
      Entry& e = entry(field.name, flag);
      e.assign = [field](const std::string& text) -> std::string {
        for (int i = 0; i < field.count; ++i)
          if (text == field.names[i]) {
            field.value = static_cast<typename D::Value>(i);
            return {};
          }
        std::string names;
        for (int i = 0; i < field.count; ++i)
          names += (i ? ", " : "") + std::string(field.names[i]);
        return "must be one of " + names;
      };
      std::string names;
      for (int i = 0; i < field.count; ++i) names += (i ? "|" : "") + std::string(field.names[i]);
      e.option = command_.add_option(flag, e.text, field.help)
                     ->default_str(field.value_name())
                     ->type_name(names);
    } else if constexpr (std::is_same_v<std::remove_cvref_t<decltype(field.value)>, bool>) {
      const bool on_by_default = field.value;
      Entry& e = entry(field.name, on_by_default ? "--no-" + flag.substr(2) : flag);
      e.assign = [field, on_by_default](const std::string&) -> std::string {
        field.value = !on_by_default;
        return {};
      };
      e.set = [field](double v) { field.value = v != 0.0; };
      const std::string help =
          on_by_default ? std::string("turn off: ") + field.help : std::string(field.help);
      e.option = command_.add_flag(e.flag, e.flag_seen, help);
    } else {  // Seed
      Entry& e = entry(field.name, flag);
      e.assign = [field](const std::string& text) -> std::string {
        if (text.empty()) return "a seed is required";
        std::uint64_t v = 0;
        if (!read_unsigned(text, v))
          return "not an unsigned 64-bit integer (0 to 18446744073709551615)";
        field.value = v;
        return {};
      };
      e.option = command_.add_option(flag, e.text, field.help)
                     ->default_str(std::to_string(field.value))
                     ->type_name("UINT64");
    }
  });
}

}  // namespace ccge::host

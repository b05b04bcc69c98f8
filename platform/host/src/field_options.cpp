#include "field_options.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>

namespace ccge::host {

std::string flag_of(const char* field_name) {
  std::string flag = std::string("--") + field_name;
  for (char& c : flag)
    if (c == '_') c = '-';
  return flag;
}

bool read_real(const std::string& text, double& value) noexcept {
  if (text.empty()) return false;
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v, std::chars_format::general);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) return false;
  value = v;
  return true;
}

bool read_integer(const std::string& text, std::int64_t& value) noexcept {
  if (text.empty()) return false;
  std::int64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v, 10);
  if (ec != std::errc() || ptr != end) return false;
  value = v;
  return true;
}

bool read_unsigned(const std::string& text, std::uint64_t& value) noexcept {
  if (text.empty() || text[0] == '-' || text[0] == '+') return false;
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v, 10);
  if (ec != std::errc() || ptr != end) return false;
  value = v;
  return true;
}

FieldOptions::Entry& FieldOptions::entry(const char* field, const std::string& flag) {
  auto e = std::make_unique<Entry>();
  e->field = field;
  e->flag = flag;
  entries_.push_back(std::move(e));
  return *entries_.back();
}

std::string FieldOptions::apply() const {
  for (const auto& e : entries_) {
    if (e->option == nullptr || e->option->count() == 0) continue;
    if (std::string problem = e->assign(e->text); !problem.empty()) {
      const std::string shown = e->text.empty() ? "''" : e->text;
      return e->flag + " " + shown + ": " + problem;
    }
  }
  return {};
}

bool FieldOptions::given(const std::string& field_name) const {
  for (const auto& e : entries_)
    if (e->field == field_name) return e->option != nullptr && e->option->count() > 0;
  return false;
}

std::vector<std::string> FieldOptions::given_flags() const {
  std::vector<std::string> flags;
  for (const auto& e : entries_)
    if (e->option != nullptr && e->option->count() > 0) flags.push_back(e->flag);
  return flags;
}

bool FieldOptions::set_default(const std::string& field_name, double value) const {
  for (const auto& e : entries_)
    if (e->field == field_name && e->set) {
      if (e->option == nullptr || e->option->count() == 0) e->set(value);
      return true;
    }
  return false;
}

}  // namespace ccge::host

// JSON from untrusted files (the safetensors header, the config inside it): a streaming
// pre-pass bounds nesting depth, keys per object and items per array and rejects duplicate
// keys before any DOM is built, so a hostile header costs memory in proportion to its text,
// not to its token count, and two readers cannot disagree about which duplicate wins.
#pragma once

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "convmotion/convmotion.hpp"

namespace convmotion {

// `s` made safe for a one-line message: control bytes escaped, at most `max` bytes shown.
inline std::string printable(std::string_view s, size_t max = 64) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  if (s.size() > max) out += "...";
  return out;
}

// Whether `s` holds a byte that would break a one-line message or move a terminal's cursor
// (below 0x20, or DEL): names the CLI prints must be free of them.
inline bool has_control_byte(std::string_view s) {
  for (char ch : s)
    if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) return true;
  return false;
}

struct JsonShapeLimits {
  size_t max_depth;        // containers nested inside each other; 1 = one flat object
  size_t max_object_keys;  // keys in any one object
  size_t max_array_items;  // items in any one array
};

namespace detail {

class LimitChecker {
 public:
  explicit LimitChecker(const JsonShapeLimits& limits) : limits_(limits) {}
  const std::string& error() const { return error_; }

  bool null() { return item(); }
  bool boolean(bool) { return item(); }
  bool number_integer(nlohmann::json::number_integer_t) { return item(); }
  bool number_unsigned(nlohmann::json::number_unsigned_t) { return item(); }
  bool number_float(nlohmann::json::number_float_t, const std::string&) { return item(); }
  bool string(std::string&) { return item(); }
  bool binary(nlohmann::json::binary_t&) { return item(); }
  bool start_object(size_t) { return open(true); }
  bool end_object() { return close(); }
  bool start_array(size_t) { return open(false); }
  bool end_array() { return close(); }
  bool key(std::string& k) {
    Level& l = stack_.back();
    if (++l.count > limits_.max_object_keys)
      return stop("an object has more than " + std::to_string(limits_.max_object_keys) + " keys");
    if (!l.keys.insert(k).second) return stop("duplicate key \"" + printable(k) + "\"");
    return true;
  }
  bool parse_error(size_t, const std::string&, const nlohmann::detail::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    // nlohmann quotes the last token read, which can be the whole rest of the text.
    error_ = "not valid JSON: " + printable(what, 160);
    return false;
  }

 private:
  struct Level {
    bool object;
    size_t count = 0;
    std::set<std::string> keys;
  };
  bool item() {
    if (!stack_.empty() && !stack_.back().object && ++stack_.back().count > limits_.max_array_items)
      return stop("an array has more than " + std::to_string(limits_.max_array_items) + " items");
    return true;
  }
  bool open(bool object) {
    if (!item()) return false;
    if (stack_.size() >= limits_.max_depth)
      return stop("nesting is deeper than " + std::to_string(limits_.max_depth) + " levels");
    stack_.push_back(Level{object, 0, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }
  bool stop(const std::string& what) {
    error_ = what;
    return false;
  }

  JsonShapeLimits limits_;
  std::vector<Level> stack_;
  std::string error_;
};

}  // namespace detail

// Parses [first, last) after the limit pre-pass; throws Error("<context>: <what is wrong>").
inline nlohmann::json parse_checked_json(const char* first, const char* last, const JsonShapeLimits& limits,
                                         const std::string& context) {
  detail::LimitChecker checker(limits);
  if (!nlohmann::json::sax_parse(first, last, &checker))
    throw Error(context + ": " + (checker.error().empty() ? "not valid JSON" : checker.error()));
  try {
    return nlohmann::json::parse(first, last);
  } catch (const nlohmann::json::exception& e) {
    // Unreachable when the pre-pass accepted the text; kept so nothing escapes untranslated.
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    throw Error(context + ": not valid JSON: " + printable(what, 160));
  }
}

}  // namespace convmotion

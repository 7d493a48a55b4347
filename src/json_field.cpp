#include "rcgain/json_field.hpp"

#include <functional>
#include <set>
#include <string>
#include <vector>

#include <cmath>
#include <sstream>

namespace rcgain {

std::string pointer_escape(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

namespace {
const char* type_name(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return "an array";
    case nlohmann::json::value_t::string: return "a string";
    case nlohmann::json::value_t::boolean: return "a boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: return "a number";
    default: return "an unsupported value";
  }
}
std::string show(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}
}  // namespace

void Field::fail(const std::string& reason) const { throw InputError(file_, pointer_.empty() ? "/" : pointer_, reason); }

Field Field::at(const std::string& key) const {
  if (!j_->is_object()) fail(std::string("must be an object, got ") + type_name(*j_));
  auto it = j_->find(key);
  if (it == j_->end()) throw InputError(file_, pointer_ + "/" + pointer_escape(key), "required field is missing");
  return Field(*it, file_, pointer_ + "/" + pointer_escape(key));
}

std::optional<Field> Field::find(const std::string& key) const {
  if (!j_->is_object()) fail(std::string("must be an object, got ") + type_name(*j_));
  auto it = j_->find(key);
  if (it == j_->end()) return std::nullopt;
  return Field(*it, file_, pointer_ + "/" + pointer_escape(key));
}

Field Field::at(std::size_t i) const {
  if (!j_->is_array()) fail(std::string("must be an array, got ") + type_name(*j_));
  if (i >= j_->size()) fail("has no element " + std::to_string(i));
  return Field((*j_)[i], file_, pointer_ + "/" + std::to_string(i));
}

std::size_t Field::size() const {
  if (!j_->is_array()) fail(std::string("must be an array, got ") + type_name(*j_));
  return j_->size();
}

void Field::allow_only(std::initializer_list<const char*> allowed) const {
  if (!j_->is_object()) fail(std::string("must be an object, got ") + type_name(*j_));
  for (auto it = j_->begin(); it != j_->end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw InputError(file_, pointer_ + "/" + pointer_escape(it.key()), "unknown field (allowed here: " + list + ")");
    }
  }
}

double Field::number() const {
  if (!j_->is_number()) fail(std::string("must be a number, got ") + type_name(*j_));
  double x = j_->get<double>();
  if (!std::isfinite(x)) fail("must be a finite number");
  return x;
}

double Field::nonnegative() const {
  double x = number();
  if (x < 0) fail("must be >= 0, got " + show(x));
  return x;
}

double Field::positive() const {
  double x = number();
  if (!(x > 0)) fail("must be > 0, got " + show(x));
  return x;
}

int Field::integer() const {
  double x = number();
  if (x != std::floor(x) || std::fabs(x) > 1e9) fail("must be an integer, got " + show(x));
  return static_cast<int>(x);
}

std::string Field::string() const {
  if (!j_->is_string()) fail(std::string("must be a string, got ") + type_name(*j_));
  return j_->get<std::string>();
}

std::vector<double> Field::numbers() const {
  std::size_t n = size();
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = at(i).number();
  return v;
}

namespace {

/// A library message made fit for a user: without nlohmann's "[json.exception.…] " id, with
/// non-printable bytes as '?', and no longer than a line.
std::string clean_message(const std::string& what) {
  std::string m = what;
  if (!m.empty() && m[0] == '[') {
    const auto k = m.find("] ");
    if (k != std::string::npos) m = m.substr(k + 2);
  }
  for (char& c : m)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  if (m.size() > 160) m = m.substr(0, 157) + "...";
  return m;
}

/// RFC 6901 escaping of one reference token.
std::string pointer_token(const std::string& key) {
  std::string t;
  for (char c : key) t += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
  return t.size() > 60 ? t.substr(0, 57) + "..." : t;
}

/// Where the parser is, as a JSON pointer, and the keys seen in each open object: a certifying
/// tool refuses a duplicate key (nlohmann keeps the last silently, so two readers of one file
/// could disagree on what it says).
struct TooDeep {
  std::string pointer;
};

struct KeyTracker {
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;
    long index = 0;
  };
  std::vector<Frame> frames;
  std::string duplicate_pointer;

  std::string pointer() const {
    std::string p;
    for (const auto& f : frames) p += "/" + (f.object ? pointer_token(f.key) : std::to_string(f.index));
    return p;
  }
  void element_done() {
    if (!frames.empty() && !frames.back().object) ++frames.back().index;
  }
  bool operator()(int depth, nlohmann::json::parse_event_t ev, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    // the parser is iterative, but what reads a document afterwards (dump, comparison, the
    // recursive walks of the readers) recurses once per level: 10⁵ levels overflowed the stack
    if ((ev == E::object_start || ev == E::array_start) && depth + 1 > kMaxJsonDepth) throw TooDeep{pointer()};
    switch (ev) {
      case E::object_start: frames.push_back({true, {}, "", 0}); break;
      case E::array_start: frames.push_back({false, {}, "", 0}); break;
      case E::key: {
        Frame& f = frames.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second && duplicate_pointer.empty()) duplicate_pointer = pointer();
        break;
      }
      case E::object_end:
      case E::array_end:
        frames.pop_back();
        element_done();
        break;
      case E::value: element_done(); break;
    }
    return true;
  }
};

}  // namespace

nlohmann::json parse_json(const std::string& text, const std::string& file) {
  KeyTracker keys;
  nlohmann::json doc;
  try {
    // NaN and Infinity are not JSON; nlohmann rejects them as syntax errors, which is what we want.
    doc = nlohmann::json::parse(text, std::ref(keys));
  } catch (const TooDeep& d) {
    throw InputError(file, d.pointer.substr(0, 40) + (d.pointer.size() > 40 ? "..." : ""),
                     "nested deeper than " + std::to_string(kMaxJsonDepth) +
                         " levels (an rcgain file nests 6 at most): refused before it is read");
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file, "", "not valid JSON: " + clean_message(e.what()));
  } catch (const nlohmann::json::out_of_range& e) {
    // a number beyond the double range (1e999): name the place
    throw InputError(file, keys.pointer(), "number out of range (JSON numbers must fit a double): " + clean_message(e.what()));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file, keys.pointer(), "not valid JSON: " + clean_message(e.what()));
  }
  if (!keys.duplicate_pointer.empty())
    throw InputError(file, keys.duplicate_pointer, "duplicate key: each key may appear once in an object");
  return doc;
}

std::string dump_json(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace rcgain

#include "rcgain/json_field.hpp"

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

nlohmann::json parse_json(const std::string& text, const std::string& file) {
  try {
    // NaN and Infinity are not JSON; nlohmann rejects them as syntax errors, which is what we want.
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file, "", std::string("not valid JSON: ") + e.what());
  }
}

}  // namespace rcgain

// Scene-key reader shared by both scene parsers: quantities with units, ranges, unknown keys.
#include "scene_reader.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "scene.hpp"

namespace smatwin {
namespace {

struct Unit {
  const char* dim;
  const char* name;
  double scale;
};

// Accepted units per dimension; the first of each dimension is the SI one.
const Unit kUnits[] = {
    {"length", "m", 1.0},       {"length", "mm", 1e-3},
    {"length", "cm", 1e-2},     {"length", "um", 1e-6},
    {"time", "s", 1.0},         {"time", "ms", 1e-3},
    {"time", "us", 1e-6},       {"mass", "kg", 1.0},
    {"mass", "g", 1e-3},        {"mass", "mg", 1e-6},
    {"force", "N", 1.0},        {"force", "mN", 1e-3},
    {"force_rate", "N/s", 1.0}, {"force_rate", "mN/s", 1e-3},
    {"stiffness", "N/m", 1.0},  {"stiffness", "mN/mm", 1.0},
    {"damping", "N*s/m", 1.0},  {"bend", "N*m/rad", 1.0},
    {"bend", "mN*m/rad", 1e-3}, {"bend_damping", "N*m*s/rad", 1.0},
    {"angle", "rad", 1.0},      {"angle", "deg", M_PI / 180.0},
    {"accel", "m/s^2", 1.0},    {"velocity", "m/s", 1.0},
    {"velocity", "mm/s", 1e-3}, {"rate", "1/s", 1.0},
    {"pressure", "Pa", 1.0},    {"pressure", "MPa", 1e6},
    {"pressure", "GPa", 1e9},   {"density", "kg/m^3", 1.0},
    {"density", "g/cm^3", 1e3},
};

// What a well-formed value of each dimension looks like, for the error messages.
const char* Example(const std::string& dim) {
  if (dim == "length") return "\"20 mm\"";
  if (dim == "time") return "a duration like \"1 ms\"";
  if (dim == "mass") return "\"0.078 g\"";
  if (dim == "force") return "\"150 mN\"";
  if (dim == "force_rate") return "\"150 mN/s\"";
  if (dim == "stiffness") return "\"500 N/m\"";
  if (dim == "damping") return "\"0.1 N*s/m\"";
  if (dim == "bend") return "\"0.0015 N*m/rad\"";
  if (dim == "bend_damping") return "\"1e-6 N*m*s/rad\"";
  if (dim == "angle") return "\"20 deg\"";
  if (dim == "accel") return "\"9.81 m/s^2\"";
  if (dim == "velocity") return "\"1e-6 m/s\"";
  if (dim == "rate") return "\"20 1/s\"";
  if (dim == "pressure") return "\"200 GPa\"";
  if (dim == "density") return "\"7850 kg/m^3\"";
  return "a quantity";
}

}  // namespace

double ParseQuantity(const std::string& text, const std::string& dim, bool* ok) {
  *ok = false;
  const char* s = text.c_str();
  char* end = nullptr;
  double x = std::strtod(s, &end);
  if (end == s || !std::isfinite(x)) return 0.0;
  std::string unit(end);
  size_t a = unit.find_first_not_of(' ');
  if (a == std::string::npos) return 0.0;  // a unit is always required
  if (a != 1) return 0.0;                  // exactly one space between number and unit
  unit = unit.substr(a);
  for (const Unit& u : kUnits) {
    if (dim == u.dim && unit == u.name) {
      *ok = true;
      return x * u.scale;
    }
  }
  return 0.0;
}

TomlDoc ReadSceneDoc(const std::string& text, const std::string& path,
                     const std::vector<std::string>& overrides) {
  TomlDoc doc = ParseToml(text, path);
  for (const std::string& o : overrides) {
    TomlDoc od = ParseToml(o + "\n", "--set " + o);
    for (auto& kv : od.values) {
      std::string table = kv.first.substr(0, kv.first.find('.'));
      bool known = false;
      for (const auto& t : doc.tables) known = known || t == table;
      if (!known) doc.tables.push_back(table);
      doc.values[kv.first] = kv.second;
      doc.overridden[kv.first] = o;
    }
  }
  return doc;
}

std::string ReadSceneFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open scene file");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

SceneReader::SceneReader(const TomlDoc& doc, std::vector<std::string> tables)
    : doc_(doc), tables_(std::move(tables)) {}

void SceneReader::Fail(const std::string& key, const std::string& msg) const {
  auto o = doc_.overridden.find(key);
  if (o != doc_.overridden.end())
    throw std::runtime_error("--set " + o->second + ": " + key + ": " + msg);
  auto it = doc_.values.find(key);
  int line = it == doc_.values.end() ? 0 : it->second.line;
  throw std::runtime_error(doc_.file + ":" + std::to_string(line) + ": " + key + ": " + msg);
}

const TomlValue* SceneReader::Get(const std::string& key) {
  auto it = doc_.values.find(key);
  if (it == doc_.values.end()) return nullptr;
  used_.insert(key);
  return &it->second;
}

void SceneReader::Quantity(const std::string& key, const std::string& dim, double* out, double lo,
                           double hi) {
  const TomlValue* v = Get(key);
  if (!v) return;
  std::string expect = std::string("expected ") + Example(dim);
  if (v->kind != TomlValue::Kind::kString) Fail(key, expect);
  bool ok = false;
  double x = ParseQuantity(v->str, dim, &ok);
  if (!ok) Fail(key, expect + ", got \"" + v->str + "\"");
  if (!(x >= lo && x <= hi)) Fail(key, "value \"" + v->str + "\" is out of range");
  *out = x;
}

void SceneReader::Number(const std::string& key, double* out, double lo, double hi) {
  const TomlValue* v = Get(key);
  if (!v) return;
  if (v->kind != TomlValue::Kind::kNumber) Fail(key, "expected a plain number");
  if (!(v->num >= lo && v->num <= hi))
    Fail(key, "value " + std::to_string(v->num) + " is out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
  *out = v->num;
}

void SceneReader::Integer(const std::string& key, int* out, int lo, int hi) {
  const TomlValue* v = Get(key);
  if (!v) return;
  if (v->kind != TomlValue::Kind::kNumber || !v->is_integer) Fail(key, "expected an integer");
  if (v->num < lo || v->num > hi)
    Fail(key, "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  *out = static_cast<int>(v->num);
}

void SceneReader::Bool(const std::string& key, bool* out) {
  const TomlValue* v = Get(key);
  if (!v) return;
  if (v->kind != TomlValue::Kind::kBool) Fail(key, "expected true or false");
  *out = v->boolean;
}

bool SceneReader::String(const std::string& key, std::string* out) {
  const TomlValue* v = Get(key);
  if (!v) return false;
  if (v->kind != TomlValue::Kind::kString) Fail(key, "expected a string");
  *out = v->str;
  return true;
}

void SceneReader::QuantityArray(const std::string& key, const std::string& dim,
                                std::vector<double>* out) {
  const TomlValue* v = Get(key);
  if (!v) return;
  if (v->kind != TomlValue::Kind::kArray) Fail(key, "expected an array of quantities");
  out->clear();
  for (size_t i = 0; i < v->items.size(); ++i) {
    const TomlValue& it = v->items[i];
    bool ok = false;
    double x = it.kind == TomlValue::Kind::kString ? ParseQuantity(it.str, dim, &ok) : 0.0;
    if (!ok) Fail(key, "item " + std::to_string(i) + ": expected " + Example(dim));
    out->push_back(x);
  }
}

void SceneReader::CheckAllUsed() const {
  for (const auto& t : doc_.tables) {
    bool known = false;
    for (const auto& k : tables_) known = known || k == t;
    if (known) continue;
    std::string list;
    for (const auto& k : tables_) list += (list.empty() ? "" : ", ") + k;
    throw std::runtime_error(doc_.file + ": unknown table [" + t + "] (this scene has " + list +
                             ")");
  }
  for (const auto& kv : doc_.values) {
    if (!used_.count(kv.first)) Fail(kv.first, "unknown key");
  }
}

}  // namespace smatwin

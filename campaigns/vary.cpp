#include "campaigns/vary.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Geometry>

#include "sim/noise.hpp"

namespace uvs {
namespace {

std::string Number17(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // a TOML float, not an integer
  return s;
}

// The shortest text that reads back as v (spec texts: "relative(20)", not "relative(20.0)").
std::string Shortest(double v) {
  char buf[64];
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

// Top-level comma split: "[1, 2], 3" -> "[1, 2]", "3" (choice values may be arrays or strings).
std::vector<std::string> SplitArgs(const std::string& s) {
  std::vector<std::string> out;
  int depth = 0;
  bool quoted = false;
  std::string cur;
  for (char c : s) {
    if (c == '"') quoted = !quoted;
    if (!quoted && (c == '[' || c == '{')) ++depth;
    if (!quoted && (c == ']' || c == '}')) --depth;
    if (c == ',' && depth == 0 && !quoted) {
      out.push_back(Trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(Trim(cur));
  return out;
}

bool ParseFinite(const std::string& s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0' && std::isfinite(*v);
}

bool ValidKey(const std::string& key) {
  if (key.empty() || key.front() == '.' || key.back() == '.' || key.find("..") != std::string::npos) return false;
  if (key.find('.') == std::string::npos) return false;
  for (char c : key)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

// A uniform direction on the unit sphere from two uniforms (z = 2 U1 - 1, phi = 2 pi U2).
Eigen::Vector3d Direction(double u1, double u2) {
  const double z = 2.0 * u1 - 1.0, phi = 2.0 * M_PI * u2;
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
}

}  // namespace

std::string VarySpec::Column() const {
  if (kind == Kind::kRotation) return key + ".angle_deg";
  if (kind == Kind::kOffset) return key + ".offset_m";
  return key;
}

bool ParseVary(const std::string& text, VarySpec* spec, std::string* why) {
  *spec = VarySpec{};
  spec->text = text;
  const auto eq = text.find('=');
  const auto open = text.find('(', eq == std::string::npos ? 0 : eq);
  if (eq == std::string::npos || open == std::string::npos || text.back() != ')') {
    *why = "KEY=DIST with DIST one of uniform(a,b), normal(mu,sigma), relative(pct), rotation(deg), offset(m), "
           "choice(a,b,..); found \"" + text + "\"";
    return false;
  }
  spec->key = Trim(text.substr(0, eq));
  if (!ValidKey(spec->key)) {
    *why = "a scenario key section.key before '='; found \"" + spec->key + "\"";
    return false;
  }
  const std::string name = Trim(text.substr(eq + 1, open - eq - 1));
  const std::vector<std::string> args = SplitArgs(text.substr(open + 1, text.size() - open - 2));
  auto numbers = [&](std::size_t n, const char* usage) {
    double v[2] = {0, 0};
    bool ok = args.size() == n;
    for (std::size_t i = 0; ok && i < n; ++i) ok = ParseFinite(args[i], &v[i]);
    if (!ok) *why = std::string(usage) + " with finite numbers; found \"" + text.substr(eq + 1) + "\"";
    spec->a = v[0];
    spec->b = v[1];
    return ok;
  };
  using K = VarySpec::Kind;
  if (name == "uniform") {
    spec->kind = K::kUniform;
    if (!numbers(2, "uniform(a,b)")) return false;
    if (!(spec->a < spec->b)) return *why = "uniform(a,b) with a < b; found \"" + text.substr(eq + 1) + "\"", false;
  } else if (name == "normal") {
    spec->kind = K::kNormal;
    if (!numbers(2, "normal(mu,sigma)")) return false;
    if (!(spec->b > 0)) return *why = "normal(mu,sigma) with sigma > 0; found \"" + text.substr(eq + 1) + "\"", false;
  } else if (name == "relative") {
    spec->kind = K::kRelative;
    if (!numbers(1, "relative(pct)")) return false;
    if (!(spec->a > 0 && spec->a <= 100))
      return *why = "relative(pct) with 0 < pct <= 100 (percent); found \"" + text.substr(eq + 1) + "\"", false;
  } else if (name == "rotation") {
    spec->kind = K::kRotation;
    if (!numbers(1, "rotation(deg)")) return false;
    if (!(spec->a > 0 && spec->a <= 180))
      return *why = "rotation(deg) with 0 < deg <= 180; found \"" + text.substr(eq + 1) + "\"", false;
  } else if (name == "offset") {
    spec->kind = K::kOffset;
    if (!numbers(1, "offset(m)")) return false;
    if (!(spec->a > 0)) return *why = "offset(m) with m > 0; found \"" + text.substr(eq + 1) + "\"", false;
  } else if (name == "choice") {
    spec->kind = K::kChoice;
    spec->choices = args;
    for (const std::string& c : args)
      if (c.empty()) return *why = "choice(a,b,..) with no empty value; found \"" + text.substr(eq + 1) + "\"", false;
  } else {
    *why = "a distribution uniform, normal, relative, rotation, offset or choice; found \"" + name + "\"";
    return false;
  }
  return true;
}

bool CheckBase(const VarySpec& spec, const KeyValue& base, std::string* why) {
  using K = VarySpec::Kind;
  if (spec.kind == K::kRelative && !base.shape.empty()) *why = "a number to vary relative()";
  else if (spec.kind == K::kRotation && base.shape != std::vector<int>{3, 3}) *why = "a 3x3 matrix for rotation()";
  else if (spec.kind == K::kOffset && base.shape != std::vector<int>{3}) *why = "an array of 3 numbers for offset()";
  else return true;
  return false;
}

std::vector<VarySpec> PerturbationSpecs(double intrinsics_pct, double rotation_deg, double translation_m) {
  std::vector<VarySpec> specs;
  std::string why;
  auto add = [&](const std::string& text) {
    VarySpec s;
    if (ParseVary(text, &s, &why)) specs.push_back(s);
  };
  if (intrinsics_pct > 0)
    for (const char* k : {"au", "av", "u0", "v0"}) add(std::string("estimate.") + k + "=relative(" + Shortest(intrinsics_pct) + ")");
  if (rotation_deg > 0) add("estimate.R=rotation(" + Shortest(rotation_deg) + ")");
  if (translation_m > 0) add("estimate.t=offset(" + Shortest(translation_m) + ")");
  return specs;
}

std::string Draw::Toml() const {
  if (!choice.empty()) return choice;
  if (value.shape.empty()) return Number17(value.values.at(0));
  auto row = [&](int from, int n) {
    std::string s = "[";
    for (int i = 0; i < n; ++i) s += (i ? ", " : "") + Number17(value.values.at(from + i));
    return s + "]";
  };
  if (value.shape.size() == 1) return row(0, value.shape[0]);
  std::string s = "[";
  for (int r = 0; r < value.shape[0]; ++r) s += (r ? ", " : "") + row(r * value.shape[1], value.shape[1]);
  return s + "]";
}

std::string Draw::ColumnText() const {
  if (!choice.empty()) {
    std::string c = choice;  // a CSV field: no commas or quotes
    for (char& ch : c)
      if (ch == ',' || ch == '"') ch = ';';
    return c;
  }
  return Number17(column);
}

std::uint64_t RunSeed(std::uint64_t seed, std::uint64_t run) {
  auto splitmix = [](std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  };
  return splitmix(splitmix(seed) ^ run);
}

std::vector<Draw> DrawRun(const std::vector<VarySpec>& specs, const std::vector<KeyValue>& bases,
                          std::uint64_t seed, std::uint64_t run) {
  PixelNoise rng(RunSeed(seed, run));
  std::vector<Draw> draws;
  using K = VarySpec::Kind;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const VarySpec& s = specs[i];
    Draw d;
    d.key = s.key;
    switch (s.kind) {
      case K::kUniform: d.value.values = {s.a + (s.b - s.a) * rng.Uniform()}; break;
      case K::kNormal: d.value.values = {s.a + s.b * rng.Normal()}; break;
      case K::kRelative:
        d.value.values = {bases.at(i).values.at(0) * (1.0 + s.a / 100.0 * (2.0 * rng.Uniform() - 1.0))};
        break;
      case K::kChoice: {
        const std::size_t k = s.choices.size();
        d.choice = s.choices[std::min(k - 1, static_cast<std::size_t>(static_cast<double>(k) * rng.Uniform()))];
        double v = 0;
        if (ParseFinite(d.choice, &v)) d.column = v;  // a number: binned by the report
        break;
      }
      case K::kRotation: {
        const double u1 = rng.Uniform(), u2 = rng.Uniform(), u3 = rng.Uniform();
        const double angle_deg = s.a * u3;
        const Eigen::Matrix3d base = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(bases.at(i).values.data());
        const Eigen::Matrix3d R = Eigen::AngleAxisd(angle_deg * M_PI / 180.0, Direction(u1, u2)).toRotationMatrix() * base;
        d.value.shape = {3, 3};
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) d.value.values.push_back(R(r, c));
        d.column = angle_deg;
        break;
      }
      case K::kOffset: {
        const double u1 = rng.Uniform(), u2 = rng.Uniform();
        rng.Uniform();  // the layout of rotation()
        const double len = s.a * rng.Uniform();
        const Eigen::Vector3d dir = Direction(u1, u2);
        d.value = bases.at(i);
        for (int j = 0; j < 3; ++j) d.value.values.at(j) += len * dir(j);
        d.column = len;
        break;
      }
    }
    if (s.kind == K::kUniform || s.kind == K::kNormal || s.kind == K::kRelative) d.column = d.value.values[0];
    draws.push_back(d);
  }
  return draws;
}

}  // namespace uvs

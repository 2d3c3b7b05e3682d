#include "io/scenario_io.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "core/format.hpp"
#include "io/presets_data.hpp"
#include "io/scenario_reader.hpp"
#include "io/scenario_sections.hpp"

namespace uvs {
namespace {

using namespace scenario_reading;
using namespace scenario_sections;

// TOML allows non-ASCII text only in strings and comments. toml++ 3.3.0 (Debian 12) reaches
// __builtin_unreachable (undefined behaviour, found by the scenario fuzzer) when it weighs
// some non-ASCII code points as whitespace: outside strings, and in multi-line basic strings
// ("""...""") after a backslash. So such text is refused before the parser sees it: every byte
// >= 0x80 must stand in a comment, a "..." string or a '...' / '''...''' literal string.
//
// Where a string starts is judged as TOML's grammar has it, not by the first quote: a quote
// inside a bad token (x = 9y"θ", x = 9y["θ"], x = 9y="θ") opens no string for toml++, which
// scans the token on to a value terminator and meets the non-ASCII character there (the
// 10-minute fuzz run found the first). A quote opens a string only where a token may start: at
// a line's start, after a key's `=`, after a `[` or `{` that opens an array, an inline table or
// a table header, after `,` inside them, and after a dotted key's `.`.
class NonAsciiPlacement {
 public:
  NonAsciiPlacement(const std::string& text, const std::string& file) : text_(text), file_(file) {}

  void Check() {
    const std::size_t bom = text_.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a UTF-8 BOM is allowed
    for (i_ = bom; i_ < text_.size(); ++i_) {
      const char c = text_[i_];
      if (c == '\n') {
        NewLine();
      } else if (static_cast<unsigned char>(c) >= 0x80) {
        NonAscii();
      } else if (in_ == In::kNothing) {
        Outside(c);
      } else {
        Inside(c);
      }
    }
  }

 private:
  enum class In { kNothing, kComment, kBasic, kLiteral, kMultiBasic, kMultiLiteral };

  bool Three(char c) const { return i_ + 2 < text_.size() && text_[i_ + 1] == c && text_[i_ + 2] == c; }

  void NewLine() {
    ++line_;
    if (in_ == In::kComment || in_ == In::kBasic || in_ == In::kLiteral) in_ = In::kNothing;
    if (in_ != In::kNothing) return;
    token_start_ = true;  // a key at depth 0, an element of a multi-line array
    key_position_ = brackets_.empty();
  }

  void NonAscii() const {
    if (in_ == In::kNothing || in_ == In::kMultiBasic)
      throw InputError(file_, line_, "",
                       in_ == In::kNothing ? "non-ASCII text only in strings and comments (TOML)"
                                           : "ASCII text in a multi-line \"\"\" string (use \"...\" or \'\'\'...\'\'\')",
                       "a non-ASCII character");
  }

  // An ASCII character outside strings and comments: may a token start after it?
  void Outside(char c) {
    if (c == ' ' || c == '\t') return;
    if (c == '#') {
      in_ = In::kComment;
      return;
    }
    const bool start = token_start_;
    token_start_ = false;
    switch (c) {
      case '"':
      case '\'':
        if (start) Open(c);  // else a bad token's character: what follows stays outside
        return;
      case '[':
      case '{':
        if (!start) return;
        // a table header ([ and [[ at a key's place) and an inline table read keys; an array values
        key_position_ = c == '{' || (key_position_ && (brackets_.empty() || brackets_ == "["));
        brackets_.push_back(c);
        token_start_ = true;
        return;
      case ']':
      case '}':
        if (!brackets_.empty()) brackets_.pop_back();
        key_position_ = false;
        return;
      case '=':
        token_start_ = key_position_ && !start;  // after a key: its value; any other '=' is a bad token's
        key_position_ = false;
        return;
      case ',':
        if (brackets_.empty()) return;
        token_start_ = true;
        key_position_ = brackets_.back() == '{';
        return;
      case '.':
        token_start_ = key_position_ && !start;  // a dotted key's next part; in a value, a number's
        return;
      default:
        return;  // a bare key's or a value's character
    }
  }

  void Open(char quote) {
    const bool three = Three(quote);
    if (three) i_ += 2;
    in_ = quote == '"' ? (three ? In::kMultiBasic : In::kBasic) : (three ? In::kMultiLiteral : In::kLiteral);
  }

  // An ASCII character inside a string or a comment: where it ends.
  void Inside(char c) {
    switch (in_) {
      case In::kBasic:
        if (c == '\\') ++i_;  // an escape: the next character is not the closing quote
        else if (c == '"') Close(0);
        break;
      case In::kMultiBasic:
        if (c == '\\' && i_ + 1 < text_.size() && text_[i_ + 1] != '\n') ++i_;
        else if (c == '"' && Three(c)) Close(2);
        break;
      case In::kLiteral:
        if (c == '\'') Close(0);
        break;
      case In::kMultiLiteral:
        if (c == '\'' && Three(c)) Close(2);
        break;
      case In::kComment:
      case In::kNothing:
        break;
    }
  }

  // The closing quote at i_ and `more` more of its delimiter; a multi-line string's content may
  // end in up to two quotes of its own ("""a"""" is a").
  void Close(int more) {
    const char q = text_[i_];
    i_ += more;
    for (int k = 0; more && k < 2 && i_ + 1 < text_.size() && text_[i_ + 1] == q; ++k) ++i_;
    in_ = In::kNothing;
    token_start_ = false;
  }

  const std::string& text_;
  const std::string& file_;
  std::size_t i_ = 0;
  int line_ = 1;
  In in_ = In::kNothing;
  std::string brackets_;      // the [ and { open outside strings, innermost last
  bool token_start_ = true;   // a token (key, value, string) may start at the next character
  bool key_position_ = true;  // a key is read here: '=' ends it, '.' continues it
};

void CheckNonAsciiPlacement(const std::string& text, const std::string& file) {
  NonAsciiPlacement(text, file).Check();
}

// A value as written, with where it was given (RawValue). The line is the value's own,
// which is the key's line (io's other errors name it too).
RawValue ReadRaw(const Reader& rd, const toml::node& n, const std::string& key) {
  RawValue r;
  using T = RawValue::Type;
  r.type = n.is_string() ? T::kString : n.is_integer() ? T::kInteger : n.is_floating_point() ? T::kFloat
           : n.is_boolean() ? T::kBoolean : n.is_array() ? T::kArray : n.is_table() ? T::kTable : T::kDateTime;
  r.text = TomlText(n);
  if (n.is_string()) r.string = n.value<std::string>().value();
  if (const toml::array* a = n.as_array())
    for (const toml::node& e : *a) r.items.push_back(ReadRaw(rd, e, key));
  r.file = rd.Where(key);
  r.line = rd.Line(&n, key);
  return r;
}

// [tune] and [campaign]: the options of `uvs tune` and `uvs campaign`, kept as written for
// those commands to check (tune/tune_io, campaigns/campaign_io): a command that does not read
// them (uvs simulate) runs whatever they hold.
RawTable ReadRawTable(const Reader& rd, const toml::table& t, const std::string& section) {
  RawTable out;
  for (auto&& [k, v] : t) {
    const std::string key(k.str());
    out[key] = ReadRaw(rd, v, section + "." + key);
  }
  return out;
}

void ApplyOverride(toml::table* root, const std::string& spec, std::set<std::string>* keys) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--set", 0, spec, "section.key=value", '"' + spec + '"');
  const std::string path = spec.substr(0, eq), value = spec.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  for (const std::string& p : parts)
    if (p.empty()) throw InputError("--set", 0, path, "section.key=value", '"' + spec + '"');
  toml::table* t = root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* n = t->get(parts[i]);
    if (!n) {
      t->insert(parts[i], toml::table{});
      n = t->get(parts[i]);
    }
    if (!n->is_table()) throw InputError("--set", 0, path, "a key inside a table", Describe(*n));
    t = n->as_table();
  }
  // The value in TOML syntax; a bare word (sim.mode=sampled) is taken as a string.
  toml::table parsed;
  try {
    CheckNonAsciiPlacement("v = " + value, "--set " + spec);  // toml++'s undefined behaviour, above
    parsed = toml::parse("v = " + value);
  } catch (const std::exception&) {  // InputError or toml::parse_error: not a TOML value
    parsed = toml::table{};
    parsed.insert("v", value);
  }
  t->insert_or_assign(parts.back(), *parsed.get("v"));
  keys->insert(path);
}

}  // namespace

bool ReadScenarioNumbers(const std::string& text, const std::string& key, KeyValue* value) {
  toml::table root;
  try {
    root = toml::parse(text, std::string_view("scenario"));
  } catch (const toml::parse_error&) {
    return false;
  }
  const toml::node* n = toml::at_path(root, key).node();
  if (!n) return false;
  *value = KeyValue{};
  auto number = [](const toml::node& x, double* v) {
    if (const auto f = x.value<double>()) return *v = *f, true;  // integers convert too
    return false;
  };
  double v = 0;
  if (number(*n, &v)) return value->values = {v}, true;
  const toml::array* a = n->as_array();
  if (!a || a->empty()) return false;
  if ((*a)[0].is_array()) {
    const int rows = static_cast<int>(a->size());
    int cols = -1;
    for (const toml::node& r : *a) {
      const toml::array* ra = r.as_array();
      if (!ra || (cols >= 0 && static_cast<int>(ra->size()) != cols)) return false;
      cols = static_cast<int>(ra->size());
      for (const toml::node& x : *ra) {
        if (!number(x, &v)) return false;
        value->values.push_back(v);
      }
    }
    value->shape = {rows, cols};
    return true;
  }
  for (const toml::node& x : *a) {
    if (!number(x, &v)) return false;
    value->values.push_back(v);
  }
  value->shape = {static_cast<int>(a->size())};
  return true;
}

Scenario ParseScenario(const std::string& text, const std::string& source_name,
                       const std::vector<std::string>& overrides, ScenarioNeeds needs) {
  CheckNonAsciiPlacement(text, source_name);
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    throw InputError(source_name, static_cast<int>(e.source().begin.line), "",
                     "valid TOML", std::string(e.description()));
  }
  std::set<std::string> overridden;
  for (const std::string& o : overrides) ApplyOverride(&root, o, &overridden);
  const Reader rd(source_name, overridden);
  const bool full = needs == ScenarioNeeds::kFull;

  Scenario s;
  rd.CheckKeys(root, "", {"name", "description", "robot", "camera", "estimate", "features", "task",
                          "gains", "adaptation", "sim", "noise", "tune", "controller", "campaign"});
  s.name = rd.String(root, "", "name", std::string("unnamed"));
  s.description = rd.String(root, "", "description", std::string());
  ReadRobot(rd, *rd.Table(root, "", "robot", true), &s);
  ReadFeatures(rd, *rd.Table(root, "", "features", true), &s);
  if (const toml::table* ct = rd.Table(root, "", "controller", false)) ReadController(rd, *ct, &s);
  if (const toml::table* c = rd.Table(root, "", "camera", full)) ReadCamera(rd, *c, &s);
  if (const toml::table* e = rd.Table(root, "", "estimate", full)) ReadEstimate(rd, *e, &s);
  const toml::table* task = rd.Table(root, "", "task", full);
  if (task) ReadTask(rd, *task, &s);
  if (const toml::table* g = rd.Table(root, "", "gains", full)) ReadGains(rd, *g, &s);
  ReadAdaptation(rd, rd.Table(root, "", "adaptation", false), &s);
  ReadSim(rd, rd.Table(root, "", "sim", false), &s);
  ReadNoise(rd, rd.Table(root, "", "noise", false), &s);
  if (const toml::table* t = rd.Table(root, "", "tune", false)) s.tune = ReadRawTable(rd, *t, "tune");
  if (const toml::table* t = rd.Table(root, "", "campaign", false)) s.campaign = ReadRawTable(rd, *t, "campaign");

  if (task && s.task.desired_pixels) {
    if (!s.has_camera)
      rd.Fail(task->get("desired_pixels"), "task.desired_pixels", "a [camera] to turn pixels into joints", "none");
    const PoseFit fit = SolveDesiredPose(s.robot, s.features, s.camera.Theta(),
                                         *s.task.desired_pixels, s.task.q0);
    s.task.desired_q = fit.q;
    s.task.desired_residual_px = fit.residual_px;
    if (fit.residual_px > s.sim.converged_px) {
      s.warnings.push_back(source_name + ":" +
                           std::to_string(task->get("desired_pixels")->source().begin.line) +
                           ": task.desired_pixels unreachable by " + Num(fit.residual_px) + " px");
    }
  }
  if (task && s.has_camera) CheckViews(rd, *task, *rd.Table(root, "", "camera", true), &s);
  return s;
}

Scenario LoadScenarioFile(const std::string& path, const std::vector<std::string>& overrides,
                          ScenarioNeeds needs) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "a readable scenario file", "cannot open it");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseScenario(ss.str(), path, overrides, needs);
}

const std::vector<PresetInfo>& ScenarioPresets() {
  static const std::vector<PresetInfo> presets = [] {
    std::vector<PresetInfo> out;
    for (const EmbeddedPreset& e : EmbeddedPresets()) {
      PresetInfo p;
      p.name = e.name;
      p.text = e.text;
      const toml::table t = toml::parse(p.text, "preset:" + p.name);
      p.description = t["description"].value_or(std::string());
      out.push_back(p);
    }
    return out;
  }();
  return presets;
}

Scenario LoadScenarioPreset(const std::string& name, const std::vector<std::string>& overrides,
                            ScenarioNeeds needs) {
  std::string list;
  for (const PresetInfo& p : ScenarioPresets()) {
    if (p.name == name) return ParseScenario(p.text, "preset:" + name, overrides, needs);
    list += (list.empty() ? "" : ", ") + p.name;
  }
  throw InputError("--preset", 0, "", "one of " + list, '"' + name + '"');
}

}  // namespace uvs

// Hostile but ordinary input (issue 11): every integer key range-checked before its conversion,
// a float key given a huge integer, tolerances that still mean an integration, [tune] and
// [campaign] kept as written with their lines (their owners check them), CSV rows of the
// wrong length or with NUL bytes.
#include <algorithm>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "io/csv_io.hpp"
#include "io/errors.hpp"
#include "io/scenario_io.hpp"
#include "tests/common/files.hpp"

namespace uvs {
namespace {

// The InputError of loading thesis-sim2 with one --set override (its message), or "" when it loads.
std::string ErrorOf(const std::string& set) {
  try {
    LoadScenarioPreset("thesis-sim2", {set});
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// toml++ 3.3.0 reaches __builtin_unreachable on some non-ASCII code points where it weighs
// whitespace (fuzz/regressions/scenario/toml-unreachable-*): such text is refused before the
// parser; non-ASCII text in comments and strings stays fine.
TEST(InputLimits, NonAsciiTextOutsideStringsIsRefusedBeforeTheParser) {
  const std::string preset = ScenarioPresets().front().text;
  const auto parse_error = [&](const std::string& extra) -> std::string {
    try {
      ParseScenario(preset + extra, "s.toml");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  // The fuzzer's input: a bare key followed by U+FEDF.
  const std::string crash = std::string("name1amen\xEF\xBB\x9F", 12) + std::string("\0e", 2);
  EXPECT_NE(parse_error(std::string("\n") + crash).find("non-ASCII"), std::string::npos);
  const int last = 2 + static_cast<int>(std::count(preset.begin(), preset.end(), '\n'));  // the line after the preset's
  const std::string bare = parse_error("\nx\xC2\xA1 = 1\n");  // U+00A1 after a bare key
  EXPECT_NE(bare.find("s.toml:" + std::to_string(last)), std::string::npos) << bare;
  EXPECT_NE(parse_error("\nd = \"\"\"a\\\xC3\xA9\"\"\"\n").find("multi-line"), std::string::npos);
  // Allowed: comments, strings, literal strings, a leading BOM.
  EXPECT_EQ(parse_error("\n# Th\xC3\xA8se, \xC2\xA1\n"), "");
  const std::string named = std::string("name = \"Th\xC3\xA8se\" # \xEF\xBB\x9F\n") +
                            preset.substr(preset.find('\n', preset.find("name =")) + 1);
  ASSERT_NE(preset.find("name ="), std::string::npos);
  EXPECT_EQ(ParseScenario(named, "s.toml").name, "Th\xC3\xA8se");
  EXPECT_EQ(ParseScenario("\xEF\xBB\xBF" + preset, "s.toml").name, ParseScenario(preset, "s.toml").name);
}

// A quote inside a bad token opens no string for toml++ (it scans the token on to a value
// terminator): the 10-minute fuzz run's input (fuzz/regressions/scenario/
// toml-unreachable-quote-in-token-*) had `name = 999..9y999"thesis-si<U+FEEF>m2"`. Where TOML
// opens a string, non-ASCII text stays allowed.
TEST(InputLimits, AQuoteInsideABadTokenOpensNoString) {
  const std::string preset = ScenarioPresets().front().text;
  const auto error_of = [&](const std::string& extra) -> std::string {
    try {
      ParseScenario(preset + "\n" + extra + "\n", "s.toml");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const std::string theta = "\xCE\xB8", feef = "\xEF\xBB\xAF";  // U+03B8, U+FEEF: both reach it
  for (const std::string& bad : {"x = 9y999\"a" + feef + "b\"", "x = 9y[\"" + theta + "\"]", "x = 9y=\"" + theta + "\"",
                                 "x = 1.'" + theta + "'", "x = 1 \"" + theta + "\"", "x = [9y\"" + theta + "\"]",
                                 "x = \"a\"\"" + theta + "\"", "[t] \"" + theta + "\""}) {
    const std::string e = error_of(bad);
    EXPECT_NE(e.find("non-ASCII text only in strings and comments"), std::string::npos) << bad << ": " << e;
  }
  // Strings where TOML has them (in [campaign], kept as written, so that no key is unknown):
  // quoted and dotted keys, arrays, inline tables, multi-line literal strings, table headers.
  for (const std::string& good :
       {"[campaign]\n\"" + theta + "\" = 1", "[campaign]\na.'" + theta + "'.b = 2", "[campaign]\nx = [1.5, '" + theta + "']",
        "[campaign]\nt = {a = \"" + theta + "\", '" + theta + "' = [\"" + theta + "\"]}",
        "[campaign]\nm = '''" + theta + "\n" + theta + "''''", "[campaign]\nx = [\n  \"" + theta + "\",\n]",
        "[campaign.'" + theta + "']", "[[campaign.\"" + theta + "\"]]"}) {
    const std::string e = error_of(good);
    EXPECT_EQ(e.find("non-ASCII"), std::string::npos) << good << ": " << e;
  }
}

TEST(InputLimits, IntegerKeysAreRangeCheckedBeforeConversion) {
  // 2^32 truncated to int 0 (then erase(begin() - 1): a segfault); 2^31 ran as no delay.
  for (const char* set : {"adaptation.record_max=4294967296", "adaptation.record_max=0", "adaptation.record_max=-1",
                          "adaptation.record_max=2.5", "sim.delay_samples=2147483648", "sim.delay_samples=-1",
                          "noise.seed=-1"}) {
    const std::string key = std::string(set).substr(0, std::string(set).find('='));
    const std::string err = ErrorOf(set);
    EXPECT_NE(err.find("key '" + key + "'"), std::string::npos) << set << ": " << err;
    EXPECT_NE(err.find("an integer in ["), std::string::npos) << set << ": " << err;
  }
  EXPECT_EQ(ErrorOf("adaptation.record_max=1000"), "");  // the documented maximum (README "Resource limits")
  EXPECT_EQ(ErrorOf("sim.delay_samples=3"), "");
  EXPECT_EQ(LoadScenarioPreset("thesis-sim2", {"sim.delay_samples=3"}).sim.delay_samples, 3);
}

TEST(InputLimits, ImageSizeIsCheckedBeforeConversion) {
  // 3e9 was float -> int UB, then a false "outside the image".
  for (const char* set : {"camera.image_size=[3e9, 480]", "camera.image_size=[640, 4294967296]",
                          "camera.image_size=[640.5, 480]", "camera.image_size=[0, 480]"}) {
    const std::string err = ErrorOf(set);
    EXPECT_NE(err.find("key 'camera.image_size'"), std::string::npos) << set << ": " << err;
  }
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"camera.image_size=[1000000, 1000]"});
  EXPECT_EQ(s.camera.width, 1000000);
}

TEST(InputLimits, HugeIntegerForAFloatKeyReadsAsAFloat) {
  // 2^53 + 1 has no double: toml++'s value<double>() is empty ("bad optional access").
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"gains.K1=9007199254740993"});
  EXPECT_EQ(s.gains.K1, 9007199254740992.0);
  const std::string err = ErrorOf("gains.Kp=-9007199254740993");
  EXPECT_NE(err.find("key 'gains.Kp'"), std::string::npos) << err;
}

TEST(InputLimits, ToleranceBounds) {
  for (const char* set : {"sim.rtol=1e5", "sim.rtol=1e-15", "sim.rtol=0.05", "sim.atol=1e3", "sim.atol=0"}) {
    const std::string key = std::string(set).substr(0, std::string(set).find('='));
    const std::string err = ErrorOf(set);
    EXPECT_NE(err.find("key '" + key + "'"), std::string::npos) << set << ": " << err;
    EXPECT_NE(err.find("a number in "), std::string::npos) << set << ": " << err;
  }
  EXPECT_EQ(ErrorOf("sim.rtol=1e-14"), "");
  EXPECT_EQ(ErrorOf("sim.rtol=1e-2"), "");
  EXPECT_EQ(ErrorOf("sim.atol=1e-2"), "");
}

// [tune] and [campaign] hold the options of uvs tune and uvs campaign: io keeps each entry as
// written, with its file and line, for those commands to check (tests/tune/test_tune_io.cpp,
// tests/campaigns/test_plan.cpp), so a bad value there does not stop the scenario from loading.
TEST(InputLimits, TuneAndCampaignTablesAreKeptAsWrittenWithTheirLines) {
  std::string text;
  for (const PresetInfo& p : ScenarioPresets())
    if (p.name == "thesis-sim2") text = p.text;
  ASSERT_FALSE(text.empty());
  const std::string head = text + "\n[tune]\n";
  const int first = 1 + static_cast<int>(std::count(head.begin(), head.end(), '\n'));  // the line after [tune]
  const Scenario s = ParseScenario(head + "max_evals = 1e30\nfix = \"K2=\"\ntorque_limit = [0.5, 2]\n"
                                          "no_such_key = { a = 1, \"b c\" = [true] }\n[campaign]\nvary = [\n  \"x=\",\n  3]\n",
                                   "t.toml", {"tune.seed=-1"});
  ASSERT_EQ(s.tune.size(), 5u);
  EXPECT_EQ(s.tune.at("max_evals").text, "1e+30");
  EXPECT_EQ(s.tune.at("max_evals").type, RawValue::Type::kFloat);
  EXPECT_EQ(s.tune.at("max_evals").line, first);
  EXPECT_EQ(s.tune.at("max_evals").file, "t.toml");
  EXPECT_EQ(s.tune.at("fix").text, "\"K2=\"");
  EXPECT_EQ(s.tune.at("fix").string, "K2=");
  EXPECT_EQ(s.tune.at("torque_limit").text, "[0.5, 2]");
  EXPECT_EQ(s.tune.at("no_such_key").text, "{ a = 1, \"b c\" = [true] }");
  EXPECT_EQ(s.tune.at("seed").file, "--set tune.seed");  // a --set value names the flag
  EXPECT_EQ(s.tune.at("seed").line, 0);
  const RawValue& vary = s.campaign.at("vary");
  ASSERT_EQ(vary.items.size(), 2u);
  EXPECT_EQ(vary.line, first + 5);
  EXPECT_EQ(vary.items[0].line, first + 6);  // each element its own line
  EXPECT_EQ(vary.items[1].type, RawValue::Type::kInteger);
  EXPECT_EQ(vary.items[1].line, first + 7);
  // Written back (scenario.toml of an output folder, tuned.toml), the table reads back the same.
  const Scenario back = ParseScenario(ScenarioToToml(s), "back.toml");
  ASSERT_EQ(back.tune.size(), s.tune.size());
  for (const auto& [k, v] : s.tune) EXPECT_EQ(back.tune.at(k).text, v.text) << k;
  // The tables themselves must still be tables.
  for (const char* bad : {"\ntune = 3\n", "\ncampaign = \"x\"\n"}) {
    std::string top = text;
    top.insert(top.find('\n') + 1, bad);
    EXPECT_THROW(ParseScenario(top, "t.toml"), InputError) << bad;
  }
}

TEST(InputLimits, CoincidentPointsWarn) {
  const Scenario s = LoadScenarioPreset(
      "thesis-sim2", {"features.points=[[0.01, 0.02, 0.03], [0.01, 0.02, 0.03], [0.01, 0.02, 0.03]]"});
  ASSERT_EQ(s.warnings.size(), 3u);
  EXPECT_NE(s.warnings[0].find("features.points 1 and 2 coincide"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[2].find("only 1 distinct point"), std::string::npos) << s.warnings[2];
  EXPECT_TRUE(LoadScenarioPreset("thesis-sim2").warnings.empty());
}

TEST(InputLimits, LongValuesAreCutInMessages) {
  const std::string err = ErrorOf("sim.mode=" + std::string(5000, 'x'));
  EXPECT_NE(err.find("key 'sim.mode'"), std::string::npos) << err.substr(0, 300);
  EXPECT_LT(err.size(), 400u) << err.substr(0, 300);
  EXPECT_NE(err.find("\xE2\x80\xA6"), std::string::npos) << err;
}

TEST(CsvRead, EveryRowHasTheHeadersFieldCount) {
  // A cut last row ("80.01,1.6") was read past its end by identify --compare, verify, report.
  const std::string path = WriteTempFile("uvs_limits_", "t,q1,q2\n0,1,2\n0.1,1,2\n80.01,1.6\n");
  try {
    ReadCsvFile(path);
    ADD_FAILURE() << "a short row was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 4) << e.what();
    EXPECT_NE(std::string(e.what()).find("3 fields"), std::string::npos) << e.what();
  }
  const std::string longer = WriteTempFile("uvs_limits_", "t,q1\n0,1\n0.1,1,2\n");
  EXPECT_THROW(ReadCsvFile(longer), InputError);
  const CsvTable t = ReadCsvFile(WriteTempFile("uvs_limits_", "t,q1\n0,1\n0.1,\n"));  // an empty last field is NaN, not short
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_TRUE(std::isnan(t.rows[1][1]));
  std::remove(path.c_str());
  std::remove(longer.c_str());
}

TEST(CsvRead, NulBytesInFieldsAreRejected) {
  // "457.43\0garbage" read as 457.43, a lone "\0" as 0.
  for (const std::string& field : {std::string("457.43\0garbage", 14), std::string("\0", 1)}) {
    const std::string path = WriteTempFile("uvs_limits_", "t,u1\n0," + field + "\n");
    try {
      ReadCsvFile(path);
      ADD_FAILURE() << "a NUL byte was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.line(), 2) << e.what();
      EXPECT_EQ(e.key(), "u1") << e.what();
    }
    std::remove(path.c_str());  // the same in a log: tests/identify/test_log.cpp
  }
}

}  // namespace
}  // namespace uvs

// Logged data for `uvs identify`: every bad-log case names its line; --skip-bad-rows
// counts and lists them; subsampling and the time window.
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "identify/log_io.hpp"
#include "io/errors.hpp"
#include "tests/common/files.hpp"

namespace uvs {
namespace {

// n = 1 joint, p = 1 point (the reader does not care whether that identifies anything).
const char* kHeader = "t,q1,u1,v1,extra\n";

std::string Good(int rows) {
  std::string s = kHeader;
  for (int i = 0; i < rows; ++i)
    s += std::to_string(0.1 * i) + "," + std::to_string(0.01 * i) + ",300,200,x\n";
  return s;
}

struct BadLog {
  const char* name;
  std::string text;
  int line;
  const char* message;
};

TEST(Log, ReadsGoodRowsAndIgnoresOtherColumns) {
  LogReadReport rep;
  const IdentificationData d = ReadIdentificationLog(WriteTempFile("uvs_log_", Good(10)), 1, 1, {}, &rep);
  EXPECT_EQ(d.size(), 10);
  EXPECT_EQ(rep.rows_read, 10);
  EXPECT_DOUBLE_EQ(d.q[3](0), 0.03);
  EXPECT_DOUBLE_EQ(d.pixels[3](1), 200.0);
}

TEST(Log, BadLogsNameTheLine) {
  const std::vector<BadLog> cases = {
      {"missing column", "t,q1,u1\n0,0,1\n", 1, "column 'v1'"},
      {"non-finite", Good(3) + "0.5,nan,300,200,x\n", 5, "key 'q1': expected a finite number, found \"nan\""},
      {"inf", Good(2) + "0.5,0.1,inf,200,x\n", 4, "key 'u1'"},
      {"not a number", Good(2) + "0.5,abc,300,200,x\n", 4, "found \"abc\""},
      {"empty field", Good(2) + "0.5,,300,200,x\n", 4, "key 'q1': expected a finite number, found an empty field"},
      {"too few fields", Good(2) + "0.5,0.1,300\n", 4, "expected 5 fields, as the header, found 3 fields"},
      {"too many fields", Good(2) + "0.5,0.1,300,200,x,y\n", 4, "6 fields"},
      {"time backwards", Good(4) + "0.1,0,300,200,x\n", 6, "expected time going forward (t >= the row before), found t = 0.1 after 0.3"},
  };
  for (const BadLog& c : cases) {
    try {
      ReadIdentificationLog(WriteTempFile("uvs_log_", c.text), 1, 1, {}, nullptr);
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.line(), c.line) << c.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << c.name << ": " << e.what();
      // One "expected X, found Y" per message (issue 14 item 10: "expected a good row, found a
      // finite number in column 'v1', found \"\"").
      const std::string w = e.what();
      EXPECT_EQ(w.find("expected", w.find("expected") + 1), std::string::npos) << w;
      EXPECT_EQ(w.find("found", w.find("found") + 1), std::string::npos) << w;
    }
  }
  EXPECT_THROW(ReadIdentificationLog("/nonexistent.csv", 1, 1, {}, nullptr), InputError);
}

TEST(Log, SkipBadRowsCountsAndListsThem) {
  const std::string text = Good(3) + "0.5,nan,300,200,x\n" + "0.6,0.1,300\n" + "0.7,0.2,301,201,x\n";
  LogReadOptions o;
  o.skip_bad_rows = true;
  LogReadReport rep;
  const IdentificationData d = ReadIdentificationLog(WriteTempFile("uvs_log_", text), 1, 1, o, &rep);
  EXPECT_EQ(d.size(), 4);
  ASSERT_EQ(rep.skipped.size(), 2u);
  EXPECT_EQ(rep.skipped[0].rfind("line 5:", 0), 0u) << rep.skipped[0];
  EXPECT_EQ(rep.skipped[1].rfind("line 6:", 0), 0u) << rep.skipped[1];
}

// --delimiter: a semicolon log reads as its comma twin; a decimal comma is named as such.
TEST(Log, DelimiterReadsSemicolonLogs) {
  std::string text = Good(5);
  for (char& c : text)
    if (c == ',') c = ';';
  LogReadOptions o;
  o.delimiter = ';';
  const IdentificationData d = ReadIdentificationLog(WriteTempFile("uvs_log_", text), 1, 1, o, nullptr);
  const IdentificationData comma = ReadIdentificationLog(WriteTempFile("uvs_log_", Good(5)), 1, 1, {}, nullptr);
  ASSERT_EQ(d.size(), comma.size());
  for (int k = 0; k < d.size(); ++k) {
    EXPECT_EQ(d.t[k], comma.t[k]);
    EXPECT_EQ(d.q[k], comma.q[k]);
    EXPECT_EQ(d.pixels[k], comma.pixels[k]);
  }
  try {
    ReadIdentificationLog(WriteTempFile("uvs_log_", "t;q1;u1;v1\n0;0,5;300;200\n"), 1, 1, o, nullptr);
    ADD_FAILURE() << "a decimal comma accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("decimal comma"), std::string::npos) << e.what();
  }
  // Without the option the header is one column: the message names the missing one.
  EXPECT_THROW(ReadIdentificationLog(WriteTempFile("uvs_log_", text), 1, 1, {}, nullptr), InputError);
}

TEST(Log, SubsamplingAndWindow) {
  LogReadOptions o;
  o.every = 3;
  EXPECT_EQ(ReadIdentificationLog(WriteTempFile("uvs_log_", Good(10)), 1, 1, o, nullptr).size(), 4);  // rows 0,3,6,9
  o.every = 1;
  o.max_samples = 5;
  const IdentificationData d = ReadIdentificationLog(WriteTempFile("uvs_log_", Good(100)), 1, 1, o, nullptr);
  EXPECT_EQ(d.size(), 5);
  EXPECT_GT(d.t.back(), 7.0);  // spread over the whole log, not the first five
  o.max_samples = 0;
  o.t_min = 0.25;
  o.t_max = 0.55;
  EXPECT_EQ(ReadIdentificationLog(WriteTempFile("uvs_log_", Good(10)), 1, 1, o, nullptr).size(), 3);  // 0.3 0.4 0.5
}

// Issue 14: a trajectory with measured pixels (mu, mv) is identified from them, not from the
// true u, v beside them; rows between camera instants (no measurement) are counted, not errors.
TEST(Log, MeasuredPixelColumnsAreReadWhenPresent) {
  const std::string text =
      "t,q1,u1,v1,mu1,mv1\n"
      "0,0.1,300,200,301.5,198.5\n"
      "0.1,0.2,310,210,,\n"
      "0.2,0.3,320,220,322,219\n";
  LogReadReport rep;
  const IdentificationData d = ReadIdentificationLog(WriteTempFile("uvs_log_", text), 1, 1, LogReadOptions{}, &rep);
  EXPECT_EQ(rep.pixel_columns, "mu,mv");
  ASSERT_EQ(d.size(), 2);
  EXPECT_EQ(rep.rows_without_image, 1);
  EXPECT_EQ(d.pixels[0](0), 301.5);
  EXPECT_EQ(d.pixels[1](1), 219.0);
  LogReadOptions o;
  ParsePixelColumns("u,v", "test", &o.pixel_u, &o.pixel_v);
  const IdentificationData t = ReadIdentificationLog(WriteTempFile("uvs_log_", text), 1, 1, o, &rep);
  EXPECT_EQ(rep.pixel_columns, "u,v");
  ASSERT_EQ(t.size(), 3);
  EXPECT_EQ(t.pixels[0](0), 300.0);
}

TEST(Log, PixelColumnsOptionIsCheckedAndNamesTheMissingColumn) {
  std::string u, v;
  EXPECT_THROW(ParsePixelColumns("mu", "test", &u, &v), InputError);
  EXPECT_THROW(ParsePixelColumns("mu,", "test", &u, &v), InputError);
  LogReadOptions o;
  ParsePixelColumns("du,dv", "test", &o.pixel_u, &o.pixel_v);
  try {
    ReadIdentificationLog(WriteTempFile("uvs_log_", Good(3)), 1, 1, o, nullptr);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'du1'"), std::string::npos) << e.what();
  }
  // A half-measured row (one pixel of the pair empty) is an error, not "no image".
  const std::string half = "t,q1,mu1,mv1\n0,0.1,300,\n";
  EXPECT_THROW(ReadIdentificationLog(WriteTempFile("uvs_log_", half), 1, 1, LogReadOptions{}, nullptr), InputError);
}

// "457.43\0garbage" read as 457.43, a lone "\0" as 0 (from tests/io/test_input_limits.cpp, where
// the same is checked of the CSV reader).
TEST(Log, NulBytesInFieldsAreRejected) {
  for (const std::string& field : {std::string("457.43\0garbage", 14), std::string("\0", 1)}) {
    LogReadReport rep;
    const std::string log = WriteTempFile("uvs_log_", "t,q1,u1,v1\n0,1," + field + ",2\n");
    try {
      ReadIdentificationLog(log, 1, 1, LogReadOptions{}, &rep);
      ADD_FAILURE() << "a NUL byte was accepted in a log";
    } catch (const InputError& e) {
      EXPECT_EQ(e.line(), 2) << e.what();
      EXPECT_EQ(e.key(), "u1") << e.what();
    }
    std::remove(log.c_str());
  }
}

}  // namespace
}  // namespace uvs

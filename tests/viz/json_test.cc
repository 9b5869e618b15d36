#include "viz/json.h"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>

#include "tests/viz/viz_test_util.h"

namespace splam {
namespace {

TEST(JsonObject, PrettyPrintsInInsertionOrder) {
  JsonObject json;
  json.Set("zeta", 1);
  json.Set("alpha", 2.5);
  json.Set("mid", true);
  json.Set("name", "manhattan");
  json.Set("alpha", -0.5);  // replaces in place, keeps position
  EXPECT_EQ(json.size(), 4u);
  EXPECT_EQ(json.ToString(),
            "{\n"
            "  \"zeta\": 1,\n"
            "  \"alpha\": -0.5,\n"
            "  \"mid\": true,\n"
            "  \"name\": \"manhattan\"\n"
            "}\n");
  EXPECT_EQ(JsonObject().ToString(), "{}\n");
}

TEST(JsonObject, EscapesStrings) {
  EXPECT_EQ(JsonQuote("a\"b\\c"), "\"a\\\"b\\\\c\"");
  EXPECT_EQ(JsonQuote("line1\nline2\ttab\r\b\f"),
            "\"line1\\nline2\\ttab\\r\\b\\f\"");
  EXPECT_EQ(JsonQuote(std::string("nul\0x\x01\x1f", 7)),
            "\"nul\\u0000x\\u0001\\u001f\"");
  EXPECT_EQ(JsonQuote("/ and \xCF\x83 pass"), "\"/ and \xCF\x83 pass\"");
  JsonObject json;
  json.Set("key \"quoted\"", std::string("C:\\data\\file.g2o"));
  EXPECT_EQ(json.ToString(),
            "{\n  \"key \\\"quoted\\\"\": \"C:\\\\data\\\\file.g2o\"\n}\n");
}

TEST(JsonObject, NonFiniteDoublesAreNull) {
  JsonObject json;
  json.Set("nan", std::nan(""));
  json.Set("inf", std::numeric_limits<double>::infinity());
  json.Set("-inf", -std::numeric_limits<double>::infinity());
  json.SetNull("none");
  EXPECT_EQ(json.ToString(),
            "{\n  \"nan\": null,\n  \"inf\": null,\n  \"-inf\": null,\n"
            "  \"none\": null\n}\n");
}

TEST(JsonObject, DoublesRoundTrip) {
  const double values[] = {0.1,     1.0 / 3.0, 2.0 / 3.0,         1e-300,
                           DBL_MAX, DBL_MIN,   -1234.5678,        3092.0,
                           5e-324,  0.0,       3.141592653589793, 1e21};
  for (double v : values) {
    const std::string s = JsonNumber(v);
    EXPECT_EQ(std::strtod(s.c_str(), nullptr), v) << s;
    EXPECT_EQ(s.find_first_not_of("0123456789.eE+-"), std::string::npos) << s;
  }
  EXPECT_EQ(JsonNumber(0.1), "0.1");  // shortest form, not 0.10000000000000001
  EXPECT_EQ(JsonNumber(3092.0), "3092");
}

TEST(JsonObject, IntegersAndBoolsAreExact) {
  JsonObject json;
  json.Set("min", std::numeric_limits<int64_t>::min());
  json.Set("max", std::numeric_limits<int64_t>::max());
  json.Set("size", std::numeric_limits<uint64_t>::max());
  json.Set("count", static_cast<size_t>(42));
  json.Set("int", -7);
  json.Set("yes", true);
  json.Set("no", false);
  EXPECT_EQ(json.ToString(),
            "{\n"
            "  \"min\": -9223372036854775808,\n"
            "  \"max\": 9223372036854775807,\n"
            "  \"size\": 18446744073709551615,\n"
            "  \"count\": 42,\n"
            "  \"int\": -7,\n"
            "  \"yes\": true,\n"
            "  \"no\": false\n"
            "}\n");
}

TEST(JsonObject, WritesFileAndReportsUnwritablePath) {
  JsonObject json;
  json.Set("poses", 10);
  const std::string path = ::testing::TempDir() + "json_test_summary.json";
  ASSERT_TRUE(json.Write(path).ok());
  EXPECT_EQ(testing_util::ReadFile(path), json.ToString());
  std::remove(path.c_str());

  const std::string bad = "/nonexistent-dir-splam/summary.json";
  const Status status = json.Write(bad);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find(bad), std::string::npos) << status.message();
}

TEST(JsonObject, PythonParsesOutput) {
  if (!testing_util::HaveTool("python3")) GTEST_SKIP() << "no python3";
  JsonObject json;
  json.Set("s", std::string("tab\t\"q\" \\ \x01 \xCF\x83"));
  json.Set("nan", std::nan(""));
  json.Set("x", 0.1);
  json.Set("n", -3);
  const std::string path = ::testing::TempDir() + "json_test_python.json";
  ASSERT_TRUE(json.Write(path).ok());
  const std::string cmd =
      "python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); "
      "assert list(d)==[\"s\",\"nan\",\"x\",\"n\"]; "
      "assert d[\"s\"]==\"tab\\t\\\"q\\\" \\\\ \\x01 \\u03c3\"; "
      "assert d[\"nan\"] is None and d[\"x\"]==0.1 and d[\"n\"]==-3' '" +
      path + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::remove(path.c_str());
}

}  // namespace
}  // namespace splam

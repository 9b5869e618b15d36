#include "datasets/format.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

namespace splam {
namespace {

using ::testing::HasSubstr;

class FormatTest : public ::testing::Test {
 protected:
  std::string WriteFile(const std::string& name, const std::string& text) {
    const std::string path = ::testing::TempDir() + "/format_test_" + name;
    std::ofstream out(path);
    out << text;
    paths_.push_back(path);
    return path;
  }
  void TearDown() override {
    for (const std::string& path : paths_) std::filesystem::remove(path);
  }

 private:
  std::vector<std::string> paths_;
};

TEST_F(FormatTest, DetectsFromTheFirstTag) {
  struct Case {
    const char* text;
    DatasetFormat expected;
  };
  const Case cases[] = {
      {"VERTEX_SE2 0 0 0 0\n", DatasetFormat::kG2o},
      {"# comment\n\n  EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n", DatasetFormat::kG2o},
      {"VERTEX2 0 0 0 0\n", DatasetFormat::kG2o},
      {"EDGE2 0 1 1 0 0 1 0 1 1 0 0\n", DatasetFormat::kG2o},
      {"ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n",
       DatasetFormat::kVictoriaPark},
      {"# x\nLANDMARK 1 2 11 -3 0.4 0 0.4\n", DatasetFormat::kVictoriaPark},
  };
  int i = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string path = WriteFile(std::to_string(i++), c.text);
    DatasetFormat format = DatasetFormat::kG2o;
    const Status s = DetectFormat(path, &format);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(format, c.expected);
  }
}

TEST_F(FormatTest, UnknownFirstTagIsAnError) {
  const std::string path = WriteFile("unknown", "# header\nFLASER 180 1 2 3\n");
  DatasetFormat format = DatasetFormat::kG2o;
  const Status s = DetectFormat(path, &format);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr(path + ":2: "));
  EXPECT_THAT(s.message(), HasSubstr("first tag 'FLASER'"));
}

TEST_F(FormatTest, EmptyFileIsAnError) {
  const std::string path = WriteFile("empty", "");
  DatasetFormat format = DatasetFormat::kG2o;
  const Status s = DetectFormat(path, &format);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr(path + ":1: "));
  EXPECT_THAT(s.message(), HasSubstr("empty file"));
}

TEST_F(FormatTest, MissingFileIsAnError) {
  DatasetFormat format = DatasetFormat::kG2o;
  const Status s = DetectFormat("/nonexistent/x.g2o", &format);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("cannot open '/nonexistent/x.g2o'"));
  Graph graph;
  EXPECT_FALSE(ReadDataset("/nonexistent/x.g2o", nullptr, &graph).ok());
}

TEST_F(FormatTest, ReadDatasetDispatches) {
  const std::string g2o = WriteFile("a.txt",
                                    "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
                                    "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n");
  DatasetFormat format = DatasetFormat::kVictoriaPark;
  Graph graph;
  Status s = ReadDataset(g2o, &format, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(format, DatasetFormat::kG2o);
  EXPECT_EQ(graph.poses.size(), 2u);

  const std::string victoria =
      WriteFile("b.g2o",
                "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n"
                "LANDMARK 1 2 11 -3 0.4 0 0.4\n");
  s = ReadDataset(victoria, &format, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(format, DatasetFormat::kVictoriaPark);
  EXPECT_EQ(graph.landmarks.size(), 1u);

  // The reader's error comes through with file:line.
  const std::string bad = WriteFile("c.g2o", "VERTEX_SE2 0 0 0 0\nFOO\n");
  s = ReadDataset(bad, nullptr, &graph);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr(bad + ":2: unknown tag 'FOO'"));
}

TEST(FormatNameTest, ParsesTheKnownNames) {
  DatasetFormat format = DatasetFormat::kVictoriaPark;
  ASSERT_TRUE(ParseFormatName("g2o", &format).ok());
  EXPECT_EQ(format, DatasetFormat::kG2o);
  format = DatasetFormat::kVictoriaPark;
  ASSERT_TRUE(ParseFormatName("toro", &format).ok());
  EXPECT_EQ(format, DatasetFormat::kG2o);
  ASSERT_TRUE(ParseFormatName("victoria", &format).ok());
  EXPECT_EQ(format, DatasetFormat::kVictoriaPark);
  EXPECT_STREQ(FormatName(DatasetFormat::kG2o), "g2o");
  EXPECT_STREQ(FormatName(DatasetFormat::kVictoriaPark), "victoria");

  const Status s = ParseFormatName("carmen", &format);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("unknown dataset format 'carmen'"));
  EXPECT_THAT(s.message(), HasSubstr("g2o, toro or victoria"));
  EXPECT_EQ(format, DatasetFormat::kVictoriaPark);
}

TEST(FormatRealFilesTest, DetectsTheRealFiles) {
  struct Case {
    std::string path;
    DatasetFormat expected;
    bool bundled;
  };
  const std::string shared = SPLAM_SHARED_DATASETS_DIR;
  const Case cases[] = {
      {std::string(SPLAM_SOURCE_DIR) +
           "/datasets/victoria_park/victoria_park.txt",
       DatasetFormat::kVictoriaPark, true},
      {shared + "/intel_g2o/intel.g2o", DatasetFormat::kG2o, false},
      {shared + "/manhattan_g2o/manhattan.g2o", DatasetFormat::kG2o, false},
      {shared + "/w100/w100.graph", DatasetFormat::kG2o, false},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path);
    if (!c.bundled && !std::filesystem::exists(c.path)) {
      std::cout << "absent, not checked: " << c.path << "\n";
      continue;
    }
    DatasetFormat format = DatasetFormat::kG2o;
    Graph graph;
    const Status s = ReadDataset(c.path, &format, &graph);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(format, c.expected);
    EXPECT_FALSE(graph.poses.empty());
  }
}

}  // namespace
}  // namespace splam

#include "datasets/tum_writer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "factors/angle.h"

namespace splam {
namespace {

using ::testing::HasSubstr;

// Parses the data lines (not the '#' header) into rows of 8 numbers.
std::vector<std::vector<double>> ParseRows(const std::string& text) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row;
    double value = 0;
    while (fields >> value) row.push_back(value);
    EXPECT_TRUE(fields.eof()) << "not a number in: " << line;
    EXPECT_EQ(row.size(), 8u) << line;
    rows.push_back(row);
  }
  return rows;
}

TEST(TumWriterTest, YawQuaternionAndIdOrder) {
  Estimate estimate;
  estimate.poses[7] = Eigen::Vector3d(1.0 / 3.0, -2, kPi / 2);
  estimate.poses[2] = Eigen::Vector3d(0, 0, 0);
  estimate.poses[5] = Eigen::Vector3d(4, 5, -kPi / 2);
  estimate.poses[9] = Eigen::Vector3d(0, 0, 3 * kPi / 2);  // wraps to -pi/2
  std::ostringstream out;
  const Status s = WriteTum(out, "t", estimate, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(out.str().rfind("# timestamp x y z qx qy qz qw\n", 0), 0u);
  const auto rows = ParseRows(out.str());
  ASSERT_EQ(rows.size(), 4u);
  const double h = std::sqrt(0.5);
  const std::vector<std::vector<double>> expected = {
      {2, 0, 0, 0, 0, 0, 0, 1},
      {5, 4, 5, 0, 0, 0, -h, h},
      {7, 1.0 / 3.0, -2, 0, 0, 0, h, h},
      {9, 0, 0, 0, 0, 0, -h, h},
  };
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < 8; ++c) {
      EXPECT_NEAR(rows[r][c], expected[r][c], 1e-15) << r << "," << c;
    }
  }
}

TEST(TumWriterTest, UsesTimestampsWithFullPrecision) {
  Estimate estimate;
  estimate.poses[0] = Eigen::Vector3d(1, 2, 0);
  estimate.poses[1] = Eigen::Vector3d(3, 4, 0);
  const std::map<PoseId, double> timestamps = {{0, 1305031102.175304},
                                               {1, 1305031102.211214}};
  std::ostringstream out;
  ASSERT_TRUE(WriteTum(out, "t", estimate, &timestamps).ok());
  const auto rows = ParseRows(out.str());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], 1305031102.175304);
  EXPECT_EQ(rows[1][0], 1305031102.211214);
}

TEST(TumWriterTest, MissingTimestampIsAnError) {
  Estimate estimate;
  estimate.poses[0] = Eigen::Vector3d(1, 2, 0);
  estimate.poses[1] = Eigen::Vector3d(3, 4, 0);
  const std::map<PoseId, double> timestamps = {{0, 1.0}};
  std::ostringstream out;
  const Status s = WriteTum(out, "t", estimate, &timestamps);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("no timestamp for pose 1"));
  EXPECT_TRUE(out.str().empty());
}

TEST(TumWriterTest, WritesAFileAndReportsAnUnwritablePath) {
  Estimate estimate;
  estimate.poses[0] = Eigen::Vector3d(1, 2, kPi / 2);
  const std::string path = ::testing::TempDir() + "/tum_writer_test.txt";
  Status s = WriteTum(path, estimate, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const auto rows = ParseRows(text.str());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_NEAR(rows[0][6], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(rows[0][7], std::sqrt(0.5), 1e-15);
  std::filesystem::remove(path);

  s = WriteTum("/nonexistent/dir/traj.txt", estimate, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(),
              HasSubstr("cannot open '/nonexistent/dir/traj.txt' for writing"));
}

}  // namespace
}  // namespace splam

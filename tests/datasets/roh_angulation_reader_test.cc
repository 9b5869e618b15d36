#include "datasets/roh_angulation_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "factors/angle.h"

namespace splam {
namespace {

class RohReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("roh_reader_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    Write("landmark.csv", "0, 0\n6, 0\n");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  std::filesystem::path dir_;
};

TEST_F(RohReaderTest, ReadsPositionsAndConvertsDegrees) {
  Write("(X1.5,Y3.0).csv", "90,-180\r\n45.5,10\n");
  RohAngulationDataset d;
  const Status s = ReadRohAngulation(dir_.string(), &d);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(d.beacons.size(), 2u);
  EXPECT_EQ(d.beacons[1], Eigen::Vector2d(6, 0));
  ASSERT_EQ(d.positions.size(), 1u);
  EXPECT_EQ(d.positions[0].sensor_pose, Eigen::Vector3d(1.5, 3.0, kPi / 2));
  ASSERT_EQ(d.positions[0].bearings_rad.size(), 2u);
  EXPECT_DOUBLE_EQ(d.positions[0].bearings_rad[0][0], kPi / 2);
  EXPECT_DOUBLE_EQ(d.positions[0].bearings_rad[0][1], kPi);  // wrapped
  EXPECT_NEAR(d.positions[0].bearings_rad[1][0], 45.5 * kPi / 180, 1e-15);
}

TEST_F(RohReaderTest, BadRowsNameFileAndLine) {
  Write("(X1.5,Y3.0).csv", "90,10\n91,nan\n");
  RohAngulationDataset d;
  Status s = ReadRohAngulation(dir_.string(), &d);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("(X1.5,Y3.0).csv:2"), std::string::npos)
      << s.message();
  Write("(X1.5,Y3.0).csv", "90,10,11\n");
  s = ReadRohAngulation(dir_.string(), &d);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(":1: 3 fields, expected 2"), std::string::npos)
      << s.message();
  Write("(X1.5,Y3.0).csv", "90,10\n");
  Write("(Xa,Y3.0).csv", "90,10\n");
  s = ReadRohAngulation(dir_.string(), &d);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("(Xa,Y3.0).csv: file name"), std::string::npos)
      << s.message();
}

TEST_F(RohReaderTest, MissingDirectoryOrLandmarksIsAnError) {
  RohAngulationDataset d;
  EXPECT_FALSE(ReadRohAngulation((dir_ / "nope").string(), &d).ok());
  std::filesystem::remove(dir_ / "landmark.csv");
  EXPECT_FALSE(ReadRohAngulation(dir_.string(), &d).ok());
}

}  // namespace
}  // namespace splam

// Replays every fuzz seed (tests/fuzz/corpus/<harness>/) and every input that
// once broke a harness (tests/fuzz/regressions/<harness>/) through all the
// harnesses, in the normal build: a fixed bug stays fixed without clang or
// libFuzzer. The files are listed when the test runs, so a new regression
// file needs no rebuild.
//
// Seed names say what the harness's reader must do with them: "ok_*" files
// must be read, "bad_*" files rejected with a "file:line:" error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/format.h"
#include "datasets/g2o_reader.h"
#include "datasets/laser_log_reader.h"
#include "datasets/victoria_park_reader.h"
#include "datasets/world.h"
#include "tests/fuzz/harnesses.h"

namespace splam {
namespace {

namespace fs = std::filesystem;

const fs::path kFuzzDir = fs::path(SPLAM_SOURCE_DIR) / "tests" / "fuzz";

std::vector<fs::path> InputsUnder(const fs::path& dir) {
  std::vector<fs::path> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name == "CMakeLists.txt" || entry.path().extension() == ".md") continue;
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<fs::path> AllInputs() {
  std::vector<fs::path> files = InputsUnder(kFuzzDir / "corpus");
  for (const char* dir : {"regressions", "known_issues"}) {
    const std::vector<fs::path> more = InputsUnder(kFuzzDir / dir);
    files.insert(files.end(), more.begin(), more.end());
  }
  return files;
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in),
                     std::istreambuf_iterator<char>());
}

// "<path>:<digits>:" at the start of the message.
bool NamesFileAndLine(const std::string& message, const std::string& path) {
  const std::string prefix = path + ":";
  if (message.compare(0, prefix.size(), prefix) != 0) return false;
  size_t i = prefix.size();
  const size_t digits = i;
  while (i < message.size() && message[i] >= '0' && message[i] <= '9') ++i;
  return i > digits && i < message.size() && message[i] == ':';
}

TEST(FuzzRegressionTest, CorpusOfEveryHarnessIsPresent) {
  for (const char* harness :
       {"g2o", "victoria_park", "format", "end_to_end", "incremental",
        "laser_log", "world", "line_extraction"}) {
    EXPECT_GE(InputsUnder(kFuzzDir / "corpus" / harness).size(), 5u)
        << "seed corpus of " << harness << " is missing or tiny";
  }
}

TEST(FuzzRegressionTest, CorpusAndRegressionsStaySmall) {
  uintmax_t bytes = 0;
  for (const fs::path& file : AllInputs()) bytes += fs::file_size(file);
  EXPECT_LT(bytes, 200u * 1024u) << "keep the committed fuzz inputs < 200 KB";
}

TEST(FuzzRegressionTest, EveryInputPassesEveryHarness) {
  const fuzz::ScratchFile scratch("regression");
  int replayed = 0;
  for (const fs::path& file : AllInputs()) {
    SCOPED_TRACE(file.string());
    const std::string input = ReadBytes(file);
    EXPECT_EQ(fuzz::CheckG2o(input), "") << "g2o harness";
    EXPECT_EQ(fuzz::CheckVictoriaPark(input), "") << "victoria_park harness";
    EXPECT_EQ(fuzz::CheckFormat(input, scratch.path()), "") << "format harness";
    EXPECT_EQ(fuzz::CheckEndToEnd(input), "") << "end_to_end harness";
    EXPECT_EQ(fuzz::CheckIncremental(input), "") << "incremental harness";
    EXPECT_EQ(fuzz::CheckLaserLog(input), "") << "laser_log harness";
    EXPECT_EQ(fuzz::CheckWorld(input), "") << "world harness";
    EXPECT_EQ(fuzz::CheckLineExtraction(input), "")
        << "line_extraction harness";
    ++replayed;
  }
  EXPECT_GT(replayed, 0);
}

TEST(FuzzRegressionTest, ReadDatasetErrorsNameFileAndLine) {
  for (const fs::path& file : AllInputs()) {
    SCOPED_TRACE(file.string());
    Graph graph;
    const Status s = ReadDataset(file.string(), nullptr, &graph);
    if (!s.ok()) {
      EXPECT_TRUE(NamesFileAndLine(s.message(), file.string())) << s.message();
    }
  }
}

// corpus/g2o/ seeds are judged by ParseG2o, corpus/victoria_park/ seeds by
// ParseVictoriaPark, corpus/laser_log/ seeds by ReadLaserLog "auto",
// corpus/world/ seeds by ReadWorld, the others by ReadDataset (format
// detection first). corpus/line_extraction/ seeds are binary scans, not
// named ok_/bad_.
TEST(FuzzRegressionTest, NamedSeedsAreReadOrRejectedAsNamed) {
  int named = 0;
  for (const fs::path& file : InputsUnder(kFuzzDir / "corpus")) {
    const std::string name = file.filename().string();
    const bool ok = name.rfind("ok_", 0) == 0;
    const bool bad = name.rfind("bad_", 0) == 0;
    if (!ok && !bad) continue;
    SCOPED_TRACE(file.string());
    ++named;
    const std::string harness = file.parent_path().filename().string();
    Graph graph;
    Status s;
    if (harness == "g2o" || harness == "victoria_park") {
      std::ifstream in(file, std::ios::binary);
      s = harness == "g2o" ? ParseG2o(in, file.string(), &graph)
                           : ParseVictoriaPark(in, file.string(), &graph);
    } else if (harness == "laser_log") {
      LaserLog log;
      s = ReadLaserLog(file.string(), "auto", &log);
    } else if (harness == "world") {
      World world;
      s = ReadWorld(file.string(), &world);
    } else {
      s = ReadDataset(file.string(), nullptr, &graph);
    }
    if (ok) {
      EXPECT_TRUE(s.ok()) << s.message();
    } else {
      EXPECT_FALSE(s.ok()) << "a bad_ seed was accepted";
      EXPECT_TRUE(NamesFileAndLine(s.message(), file.string())) << s.message();
    }
  }
  EXPECT_GT(named, 20);
}

// The inputs of bugs the fuzzers found (all fixed), with every check on.
TEST(FuzzRegressionTest, KnownIssuesStayFixed) {
  const std::vector<fs::path> files = InputsUnder(kFuzzDir / "known_issues");
  EXPECT_GE(files.size(), 5u);
  fuzz::SetKnownIssueChecks(true);
  const fuzz::ScratchFile scratch("known-issues");
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    const std::string input = ReadBytes(file);
    EXPECT_EQ(fuzz::CheckG2o(input), "") << "g2o harness";
    EXPECT_EQ(fuzz::CheckVictoriaPark(input), "") << "victoria_park harness";
    EXPECT_EQ(fuzz::CheckFormat(input, scratch.path()), "") << "format harness";
    EXPECT_EQ(fuzz::CheckEndToEnd(input), "") << "end_to_end harness";
    EXPECT_EQ(fuzz::CheckIncremental(input), "") << "incremental harness";
  }
}

// The decoder of the line_extraction harness turns the encoded real and
// synthetic scans back into scans with lines: the square room seen from its
// centre has its four walls, the one behind cut in two by the scan's start
// and end, and the first scans of the real logs have lines.
TEST(FuzzRegressionTest, LineExtractionSeedsDecodeToScansWithLines) {
  const fs::path dir = kFuzzDir / "corpus" / "line_extraction";
  const struct {
    const char* name;
    int beams;
    int min_lines, max_lines;
  } seeds[] = {{"room_360.bin", 361, 5, 5},
               {"room_360_sensor_offset.bin", 361, 5, 5},
               {"room_360_decreasing.bin", 361, 5, 5},
               {"intel_flaser1.bin", 180, 1, 20},
               {"freiburg079_flaser1.bin", 360, 1, 40},
               {"duke_laser1.bin", 181, 1, 20},
               {"mines_exp1_scan1.bin", 542, 1, 40}};
  for (const auto& seed : seeds) {
    SCOPED_TRACE(seed.name);
    LaserScan scan;
    LineExtractionOptions options;
    fuzz::DecodeLineExtractionInput(ReadBytes(dir / seed.name), &scan,
                                    &options);
    EXPECT_EQ(scan.size(), seed.beams);
    std::vector<LineObservation> lines;
    ASSERT_TRUE(ExtractLines(scan, options, &lines).ok());
    EXPECT_GE(static_cast<int>(lines.size()), seed.min_lines);
    EXPECT_LE(static_cast<int>(lines.size()), seed.max_lines);
  }
}

// The laser log harness parses in memory; the file readers must give the
// same result on the same bytes, source = the path (a .gz name aside, which
// this does not try: the committed inputs are plain text).
TEST(FuzzRegressionTest, LaserLogFileReadersMatchTheParsers) {
  int compared = 0;
  for (const fs::path& file : AllInputs()) {
    if (file.extension() == ".gz") continue;
    SCOPED_TRACE(file.string());
    const std::string text = ReadBytes(file);
    for (const char* format : {"carmen", "duke", "mines", "auto"}) {
      SCOPED_TRACE(format);
      LaserLog from_file, parsed;
      const Status r = ReadLaserLog(file.string(), format, &from_file);
      const Status p = ParseLaserLog(text, file.string(), format, &parsed);
      ASSERT_EQ(r.ok(), p.ok()) << r.message() << " vs " << p.message();
      EXPECT_EQ(r.message(), p.message());
      if (!r.ok()) continue;
      ++compared;
      EXPECT_EQ(from_file.source, parsed.source);
      EXPECT_EQ(from_file.format, parsed.format);
      ASSERT_EQ(from_file.records.size(), parsed.records.size());
      for (size_t i = 0; i < parsed.records.size(); ++i) {
        const LaserLogRecord& a = from_file.records[i];
        const LaserLogRecord& b = parsed.records[i];
        EXPECT_EQ(a.source_line, b.source_line);
        EXPECT_EQ(a.odometry, b.odometry);
        EXPECT_EQ(a.reference, b.reference);
        EXPECT_EQ(a.scan.ranges_m, b.scan.ranges_m);
        EXPECT_EQ(a.scan.bearings_rad, b.scan.bearings_rad);
      }
    }
  }
  EXPECT_GT(compared, 10);
}

}  // namespace
}  // namespace splam

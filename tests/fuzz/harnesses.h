// Fuzz harness bodies, shared by the libFuzzer binaries
// (tests/fuzz/*_fuzzer.cc) and the regression test that replays the corpus and
// the regressions in every normal build (tests/fuzz/regression_test.cc). See
// docs/reliability.md.
//
// Each Check* function feeds one input through a reader (and, for the end to
// end harness, the initial guess and a batch solve) and returns "" when every
// invariant held, otherwise a one-line description of the invariant that
// broke. A crash, a sanitizer report or a CHECK failure is a failure too; the
// caller only has to run the function.
//
// Invariants (ARCHITECTURE rule 7):
//   * a rejected input is a Status error whose message starts
//   "<source>:<line>:"
//     with 1 <= line <= max(1, lines in the input), is one line, and leaves
//     the output Graph untouched;
//   * an accepted input gives a well-formed Graph: unique ids in one id space,
//     every edge names existing vertices, no self-edge, finite measurements
//     and initial values, symmetric positive-definite information, a source
//     line inside the input, Graph::source set to the source name;
//   * g2o only: writing the graph with WriteG2o and reading it back gives the
//     same graph (exact round trip);
//   * format detection: ReadDataset on a file equals the matching stream
//     parser on the same bytes (same Status message or same Graph);
//   * end to end: after CompleteInitialGuess every vertex has a finite value or
//     the solver rejects it with a Status; a successful RunBatch returns a
//     finite estimate of every vertex, a finite cost no higher than the
//     initial one, and leaves FIX poses where they were; a successful
//     RunIncremental returns a finite estimate of every vertex and a cost
//     that is not NaN.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "factors/laser_scan.h"
#include "frontend/line_extraction.h"

namespace splam {
namespace fuzz {

/// Inputs longer than this are skipped by the end to end harness (the solver
/// is the slow part; 4 KB is ~50 g2o lines).
constexpr size_t kEndToEndMaxBytes = 4096;
/// Levenberg-Marquardt iterations of the end to end harness's batch solve.
constexpr int kEndToEndMaxIterations = 5;

/// Source name used for stream inputs: error messages must start with it.
inline constexpr const char* kSourceName = "fuzz-input";

std::string CheckG2o(std::string_view input);
std::string CheckVictoriaPark(std::string_view input);
/// Writes `input` to `scratch_path` (overwritten) and reads it through
/// DetectFormat / ReadDataset.
std::string CheckFormat(std::string_view input,
                        const std::string& scratch_path);
std::string CheckEndToEnd(std::string_view input);
/// As CheckEndToEnd, but RunIncremental (window solves, rollback and
/// escalation, marginalisation) instead of RunBatch. The marginalisation
/// policy, lag and window come from the input's size, so that mutations
/// visit all of them.
std::string CheckIncremental(std::string_view input);

/// Parses `input` in memory with ParseCarmenLog, ParseDukeLog, ParseMinesLog
/// and ParseLaserLog "auto" (the file readers are these parsers on the
/// file's text; the regression test checks that they agree). Invariants: a
/// rejected input as above and the output LaserLog untouched; an
/// accepted one has the source name, the reader's format, records in file
/// order with source lines inside the input, finite wrapped poses and times,
/// scans of >= 2 beams with as many finite, increasing bearings in
/// [-pi, pi] as finite ranges >= 0, finite 0 <= min_range < max_range and a
/// finite sensor pose; "auto" gives what the reader of the detected format
/// gives.
std::string CheckLaserLog(std::string_view input);
/// ParseWorld. Invariants: a rejected input as above with the World
/// untouched; an accepted one has name = source, finite bounds with min < max,
/// a finite start pose strictly inside them with a wrapped angle, >= 1 wall
/// of length > 0 with finite end points, finite points, targets and
/// waypoints (waypoints inside the bounds), one line per wall with alpha in
/// (-pi, pi] and d >= 0, equal to WallLine(wall) to the reader's 1e-6
/// grouping tolerance.
std::string CheckWorld(std::string_view input);

/// Beams of the scans that CheckLineExtraction decodes (a 1081-beam Hokuyo
/// and the 361-beam SICK modes fit).
constexpr int kLineExtractionMaxBeams = 1100;
/// Decodes `input` into a bounded LaserScan and options (the 8-byte header
/// and the per-beam byte code are in harnesses.cc) and runs ExtractLines.
/// Invariants: a valid scan (finite bearings) is accepted, a rejected one
/// gets a one-line message and the output untouched; every line is finite
/// with alpha in (-pi, pi], d >= 0, a symmetric positive-definite
/// covariance (a finite Cholesky factor and a positive determinant), finite
/// end points on the line (robot frame; within 3 sigma_r of the measured
/// points of its first and last beams), beams
/// first <= last inside the scan and returns, lines in beam order without
/// overlap, min_points <= num_points <= last - first + 1, length >=
/// min_length_m and RMS residual <= max_rms_sigma * sigma_range_m.
std::string CheckLineExtraction(std::string_view input);
/// The decoder of CheckLineExtraction (exposed for the regression test and
/// tests/fuzz/seeds/make_line_extraction_seeds.py's encoder).
void DecodeLineExtractionInput(std::string_view input, LaserScan* scan,
                               LineExtractionOptions* options);

/// Checks that the bugs of tests/fuzz/known_issues/ broke (docs/reliability.md,
/// "Bugs found"). All five are fixed (commit 2b04c37), so the checks are on by
/// default; SetKnownIssueChecks(false), or SPLAM_FUZZ_KNOWN_ISSUES=0 in the
/// fuzzers, switches them off, so that a future known but unfixed bug does not
/// stop fuzzing. They are:
///   * an information (or covariance) matrix whose Cholesky factor is NaN is
///     rejected (Eigen's LLT reports Success on a NaN pivot, e.g. [1e-300 0
///     1e300; 0 1 0; 1e300 0 1]);
///   * a successful RunBatch has a finite cost (a pose at 1e300 made the cost
///     inf -> inf "converge");
///   * g2o FIX poses keep their value through a solve;
///   * RunIncremental keeps landmarks that no edge observes;
///   * the incremental harness also runs graphs with several components
///     (Smoother::Update() once grew a rejected window until its int radius
///     overflowed: an endless loop in Release builds).
void SetKnownIssueChecks(bool enabled);
/// SetKnownIssueChecks(getenv("SPLAM_FUZZ_KNOWN_ISSUES") != "0").
void SetKnownIssueChecksFromEnvironment();

/// Silences glog below ERROR (Ceres' warnings on hostile inputs would flood
/// the fuzzer's output); CHECK failures still abort. Call once.
void QuietLogging();

/// A scratch file unique to this process (for CheckFormat), removed by the
/// destructor.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& tag);
  ~ScratchFile();
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace fuzz
}  // namespace splam

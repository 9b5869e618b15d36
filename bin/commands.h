// Subcommands of the `splam` CLI. Each takes the arguments after its name
// (argv[0] is the subcommand) and returns the process exit status.
#pragma once

#include <string>
#include <vector>

#include "factors/status.h"

namespace splam {

struct SmootherOptions;

int SolveCommand(int argc, char** argv);
int ConsistencyCommand(int argc, char** argv);
int TargetsCommand(int argc, char** argv);
int CompareCommand(int argc, char** argv);
int ActiveCommand(int argc, char** argv);
int LinesCommand(int argc, char** argv);

/// The flag errors gflags would report itself (and exit 1 on), found first so
/// that a command can refuse them with exit status 2 like its own checks: an
/// unknown flag, a missing value, a value that does not parse as the flag's
/// type, and a boolean given its value after a space (`--progress false`,
/// which gflags would leave behind as a stray argument). Call it before
/// gflags::ParseCommandLineNonHelpFlags.
Status CheckFlagSyntax(int argc, char** argv);

/// The items of a comma-separated flag value (none if it is empty); an empty
/// item or one given twice is an error naming `flag`.
Status SplitFlagList(const std::string& flag, const std::string& list,
                     std::vector<std::string>* items);

/// Sets the smoother's incremental knobs from --window_poses,
/// --window_iterations and --drift_tolerance (the last only if given or
/// `drift_if_default`) and validates them; the error names the flags.
Status ApplySmootherFlags(bool drift_if_default, SmootherOptions* options);

}  // namespace splam

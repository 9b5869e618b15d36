// Subcommands of the `splam` CLI. Each takes the arguments after its name
// (argv[0] is the subcommand) and returns the process exit status.
#pragma once

#include "factors/status.h"

namespace splam {

struct SmootherOptions;

int SolveCommand(int argc, char** argv);
int ConsistencyCommand(int argc, char** argv);
int TargetsCommand(int argc, char** argv);
int CompareCommand(int argc, char** argv);
int ActiveCommand(int argc, char** argv);
int LinesCommand(int argc, char** argv);

/// Sets the smoother's incremental knobs from --window_poses,
/// --window_iterations and --drift_tolerance (the last only if given or
/// `drift_if_default`) and validates them; the error names the flags.
Status ApplySmootherFlags(bool drift_if_default, SmootherOptions* options);

}  // namespace splam

// Subcommands of the `splam` CLI. Each takes the arguments after its name
// (argv[0] is the subcommand) and returns the process exit status.
#pragma once

namespace splam {

int SolveCommand(int argc, char** argv);
int ConsistencyCommand(int argc, char** argv);
int TargetsCommand(int argc, char** argv);
int CompareCommand(int argc, char** argv);
int ActiveCommand(int argc, char** argv);
int LinesCommand(int argc, char** argv);

}  // namespace splam

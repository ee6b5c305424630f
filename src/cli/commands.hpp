#pragma once
// Subcommands of the `depthavoid` command that live in their own source files.

namespace CLI {
class App;
}

namespace depthavoid {

/// Registers `depthavoid simulate` (closed-loop flights in the simulator, docs/simulation.md) with a
/// callback that runs the flight(s) and ends the program: exit 0, or 2 with a one-line
/// "depthavoid: error: ..." on stderr for bad input.
void add_simulate_command(CLI::App& app);

/// Registers `depthavoid evaluate` (corridor decisions against ground truth, docs/evaluate.md), ending
/// the program as add_simulate_command's does.
void add_evaluate_command(CLI::App& app);

}  // namespace depthavoid

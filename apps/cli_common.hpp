// Shared pieces of the command-line front end: exit codes, option validators and the way a
// subcommand registers itself. Each subcommand lives in its own <name>_command.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace contactrod::cli {

// Exit codes, documented in --help and docs/result-format.md.
constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitBadInput = 2;
constexpr int kExitSolveFailed = 3;

// A registered subcommand: its CLI11 node and what to run once the command line is parsed.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

// Checks of numeric options. CLI11's PositiveNumber, NonNegativeNumber and Range let NaN through (and
// print an unreadable range), and an unsigned option takes "-1" as 2^64 - 1.
const CLI::Validator& finitePositive();      ///< a finite number > 0
const CLI::Validator& finiteNonNegative();   ///< a finite number >= 0
const CLI::Validator& finiteNumber();        ///< any finite number
CLI::Validator finiteIn(double lo, double hi);  ///< a finite number in [lo, hi]
const CLI::Validator& nonNegativeInteger();  ///< digits only, at most 2^64 - 1 (a seed)
const CLI::Validator& nonEmptyPath();        ///< an output path that is not "" (a bad input, not an I/O error)

// `render` lives in render_command.cpp; simulate --render calls renderResultFile() on its own result.json.
Command addRenderCommand(CLI::App& app);
int renderResultFile(const std::string& result_json, const std::string& out_dir, bool quiet);

// Registration functions, one per subcommand file; main() calls them in --help order.
Command addSimulateCommand(CLI::App& app);
Command addEstimateCommand(CLI::App& app);
Command addSynthCommand(CLI::App& app);
Command addCompareCommand(CLI::App& app);
Command addConstraintsCommand(CLI::App& app);

}  // namespace contactrod::cli

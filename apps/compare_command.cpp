// `contactrod compare ESTIMATE TRUTH`: the paper's accuracy metrics (MODEL.md §8) between two result files,
// or between a result file and an experiment's measurement.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "cli_common.hpp"
#include "contactrod/scenes/result_compare.hpp"
#include "contactrod/scenes/result_io.hpp"

namespace contactrod::cli {
namespace {

struct CompareArgs {
  std::string estimate, truth, out;
  bool quiet = false;
};

/// An -o that names a folder, or one of the inputs (the comparison would replace the file it read): why, or
/// empty.
std::string badOutput(const CompareArgs& args) {
  if (args.out.empty()) return {};
  std::error_code ec;
  if (args.out.back() == '/' || std::filesystem::is_directory(args.out, ec))
    return "-o " + args.out + ": names a folder; -o takes the file to write";
  for (const std::string& input : {args.estimate, args.truth}) {
    const std::string file = resultFileAt(input);
    if (!file.empty() && std::filesystem::equivalent(file, args.out, ec))
      return "-o " + args.out + ": is the input " + file + ", which the comparison would replace";
  }
  return {};
}

int runCompare(const CompareArgs& args) {
  if (const std::string why = badOutput(args); !why.empty()) {
    std::fprintf(stderr, "contactrod: %s\n", why.c_str());
    return kExitBadInput;
  }
  Comparison comparison;
  try {
    comparison = compareResultFiles(args.estimate, args.truth);
  } catch (const ResultReadError& e) {
    std::fprintf(stderr, "contactrod: %s\n", e.what());
    return kExitBadInput;
  }
  if (!args.out.empty()) {  // first: a table that cannot be shown does not cost the file
    try {
      writeFileAtomically(args.out, comparisonJson(comparison, args.estimate, args.truth));
    } catch (const ResultWriteError& e) {
      std::fprintf(stderr, "contactrod: %s\n", e.what());
      return kExitInternal;
    }
  }
  if (!args.quiet) {
    // The table may be the only output: a standard output that cannot take it (a full disk, a closed pipe)
    // is an output that cannot be written.
    const std::string table = comparisonTable(comparison);
    if (std::fputs(table.c_str(), stdout) == EOF || std::fflush(stdout) != 0) {
      std::fprintf(stderr, "contactrod: cannot write the comparison table to standard output: %s\n",
                   std::strerror(errno));
      return kExitInternal;
    }
  }
  return kExitOk;
}

}  // namespace

Command addCompareCommand(CLI::App& app) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* compare = app.add_subcommand(
      "compare",
      "Compare an estimate with a ground truth, step by step (both result.json files of the same robot\n"
      "and scene): shape error |p_est(s) - p_true(s)| at the estimate's arc lengths (mean and max; the\n"
      "truth's centreline is interpolated by cubic Hermite), and per wall with force in either file the\n"
      "force magnitude error ||F_est| - |F_true|| and the location error |s_est - s_true| (docs/metrics.md).\n"
      "The truth may instead be an experiment's measurement (a JSON file of format\n"
      "contactrod-measurement: per step, measured centreline points with or without their arc length,\n"
      "and measured contact forces by wall id; docs/metrics.md): the shape error is then taken at the\n"
      "measured points, and only the listed contacts are compared.\n"
      "Prints a table in mm and mN; -o writes the same numbers as JSON in SI units.");
  compare->add_option("estimate", args->estimate, "Result file of the estimate (or any run), or the folder that holds it as result.json")->required();
  compare->add_option("truth", args->truth,
                      "Result file of the ground truth, or its folder (synth's OUTDIR/truth), or a measurement file")
      ->required();
  compare
      ->add_option("-o,--out", args->out,
                   "Also write the metrics as JSON to this file (written atomically; its folder is created if missing)")
      ->check(nonEmptyPath());
  compare->add_flag("-q,--quiet", args->quiet, "Do not print the table");
  return {compare, [args] { return runCompare(*args); }};
}

}  // namespace contactrod::cli

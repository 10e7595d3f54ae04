// contactrod: command-line front end. It only wires scenes, model and solver together; each
// subcommand lives in its own <name>_command.cpp and registers itself here.
#include <CLI/CLI.hpp>
#include <glog/logging.h>

#include <cerrno>
#include <csignal>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "cli_common.hpp"

namespace contactrod::cli {

namespace {

/// The number `text` holds, or why it holds none: a finite number, `accept` tells whether its value is
/// allowed (CLI11's own range checks let NaN through).
CLI::Validator finiteValidator(std::function<bool(double)> accept, std::string what, std::string name) {
  return CLI::Validator(
      [accept = std::move(accept), what](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0') return "'" + text + "' is not a number";
        if (!std::isfinite(v) || !accept(v)) return "'" + text + "' must be " + what;
        return {};
      },
      std::move(name));
}

}  // namespace

const CLI::Validator& finitePositive() {
  static const CLI::Validator validator = finiteValidator([](double v) { return v > 0.0; }, "a finite number > 0", "POSITIVE");
  return validator;
}

const CLI::Validator& finiteNonNegative() {
  static const CLI::Validator validator =
      finiteValidator([](double v) { return v >= 0.0; }, "a finite number >= 0", "NONNEGATIVE");
  return validator;
}

const CLI::Validator& finiteNumber() {
  static const CLI::Validator validator = finiteValidator([](double) { return true; }, "a finite number", "NUMBER");
  return validator;
}

CLI::Validator finiteIn(double lo, double hi) {
  char range[96];
  std::snprintf(range, sizeof range, "a finite number in [%g, %g]", lo, hi);
  return finiteValidator([lo, hi](double v) { return v >= lo && v <= hi; }, range, "NUMBER");
}

const CLI::Validator& nonEmptyPath() {
  static const CLI::Validator validator(
      [](std::string& text) -> std::string { return text.empty() ? "an empty path names no file or folder" : ""; },
      "PATH");
  return validator;
}

const CLI::Validator& nonNegativeInteger() {
  static const CLI::Validator validator(
      [](std::string& text) -> std::string {
        // Digits only: strtoull would turn "-1" into 2^64 - 1 without a word.
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
          return "'" + text + "' is not a whole number >= 0";
        errno = 0;
        std::strtoull(text.c_str(), nullptr, 10);
        if (errno == ERANGE) return "'" + text + "' is larger than " + std::to_string(std::numeric_limits<std::uint64_t>::max());
        return {};
      },
      "UINT");
  return validator;
}

}  // namespace contactrod::cli

int main(int argc, char** argv) {
  using namespace contactrod::cli;
  // Ceres logs through glog. Its messages (a minimizer's termination, its warnings) are not the tool's: every
  // outcome is in the step's status and message. Only fatal ones, which abort, remain.
  FLAGS_minloglevel = google::GLOG_FATAL;
  // A file-size limit (ulimit -f) would kill the process with SIGXFSZ in the middle of a write and leave its
  // temporaries behind; ignored, the write fails (EFBIG) and the atomic writers clean up and exit 1, as on a
  // full disk.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{
      "contactrod - shape and contact-force estimation for cable-driven notched-tube continuum robots.\n"
      "A quaternion Cosserat rod model with cable friction, superelastic NiTi and notch closure.\n"
      "All inputs and results are SI (m, N, N m, rad). Scene format: docs/scene-format.md;\n"
      "result format: docs/result-format.md.\n\n"
      "Exit status: 0 success, 1 internal error or an output that cannot be written, 2 bad or\n"
      "unreadable input (scene, mesh, result file, options), 3 a step did not converge (its status\n"
      "is in result.json; synth writes nothing then). Progress lines appear when standard error is\n"
      "a terminal.",
      "contactrod"};
  app.set_version_flag("--version", "contactrod 0.1.0");
  app.require_subcommand(1);
  // Every message of the tool starts with its name (docs/result-format.md), CLI11's parse errors too; set
  // before the subcommands are added, which take it over.
  app.failure_message([](const CLI::App* a, const CLI::Error& e) { return "contactrod: " + CLI::FailureMessage::simple(a, e); });

  const std::vector<Command> commands = {
      addSimulateCommand(app),
      addEstimateCommand(app),
      addSynthCommand(app),
      addRenderCommand(app),
      addCompareCommand(app),
      addConstraintsCommand(app),
  };

  // A mistyped subcommand (`contactrod simulat`): CLI11 would only say that a subcommand is required.
  if (argc > 1 && argv[1][0] != '-') {
    std::string names;
    bool known = false;
    for (const Command& c : commands) {
      known = known || c.app->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + c.app->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "contactrod: unknown subcommand '%s' (one of %s; contactrod --help)\n", argv[1], names.c_str());
      return kExitBadInput;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadInput;
  }
  try {
    for (const Command& c : commands)
      if (*c.app) return c.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "contactrod: internal error: %s\n", e.what());
    return kExitInternal;
  }
  return kExitInternal;
}

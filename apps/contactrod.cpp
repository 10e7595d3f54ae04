// contactrod: command-line front end. It only wires scenes, model and solver together; each
// subcommand lives in its own <name>_command.cpp and registers itself here.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "cli_common.hpp"

namespace contactrod::cli {

const CLI::Validator& finitePositive() {
  static const CLI::Validator validator(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0') return "'" + text + "' is not a number";
        if (!std::isfinite(v) || v <= 0.0) return "'" + text + "' must be a finite number > 0";
        return {};
      },
      "POSITIVE");
  return validator;
}

}  // namespace contactrod::cli

int main(int argc, char** argv) {
  using namespace contactrod::cli;
  CLI::App app{
      "contactrod - shape and contact-force estimation for cable-driven notched-tube continuum robots.\n"
      "A quaternion Cosserat rod model with cable friction, superelastic NiTi and notch closure.\n"
      "All inputs and results are SI (m, N, N m, rad). Scene format: docs/scene-format.md;\n"
      "result format: docs/result-format.md.\n\n"
      "Exit status: 0 success, 1 internal or I/O error, 2 bad input (scene, options),\n"
      "3 a step did not converge (its status is in result.json).",
      "contactrod"};
  app.set_version_flag("--version", "contactrod 0.1.0");
  app.require_subcommand(1);

  const std::vector<Command> commands = {
      addSimulateCommand(app),
      addEstimateCommand(app),
      addSynthCommand(app),
      addRenderCommand(app),
      addCompareCommand(app),
      addConstraintsCommand(app),
  };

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

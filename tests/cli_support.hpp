#pragma once
// What the end-to-end tests of the command-line tool share: running the built binary and reading what it
// wrote.
#include <sys/wait.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace contactrod::test {

/// The whole file (empty when it cannot be read).
inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Names of the entries of a folder (empty when it is not one).
inline std::set<std::string> entries(const std::filesystem::path& dir) {
  std::set<std::string> names;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

/// One word for /bin/sh, whatever it contains.
inline std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct CliRun {
  int code = -1;    ///< exit status of the binary
  std::string out;  ///< what it wrote to stdout
  std::string err;  ///< what it wrote to stderr
};

/// Run `BINARY ARGS...` with stdin from /dev/null and stdout/stderr into files in `logs`.
inline CliRun runProgram(const std::string& binary, const std::vector<std::string>& args,
                         const std::filesystem::path& logs) {
  static std::atomic<int> counter{0};
  const int n = counter++;
  const std::filesystem::path out = logs / ("stdout" + std::to_string(n) + ".txt");
  const std::filesystem::path err = logs / ("stderr" + std::to_string(n) + ".txt");
  std::string cmd = shellQuote(binary);
  for (const std::string& a : args) cmd += " " + shellQuote(a);
  cmd += " </dev/null >" + shellQuote(out.string()) + " 2>" + shellQuote(err.string());
  const int status = std::system(cmd.c_str());
  CliRun r;
  if (status != -1 && WIFEXITED(status)) r.code = WEXITSTATUS(status);
  r.out = readFile(out);
  r.err = readFile(err);
  std::error_code ec;
  std::filesystem::remove(out, ec);
  std::filesystem::remove(err, ec);
  return r;
}

}  // namespace contactrod::test

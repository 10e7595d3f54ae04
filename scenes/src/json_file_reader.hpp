#pragma once
// Reading a contactrod JSON file (a result, docs/result-format.md, or an experiment's measurement,
// docs/metrics.md) field by field, with messages that name the file and the field.
#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

#include "contactrod/scenes/result_compare.hpp"
#include "contactrod/scenes/result_io.hpp"

namespace contactrod::detail {

class JsonFileReader {
 public:
  using json = nlohmann::json;

  /// Opens `path` (or the result.json in a folder) and checks that its "format" is one of `formats`.
  JsonFileReader(const std::string& path, std::initializer_list<const char*> formats) : path_(resultFileAt(path)) {
    if (path_.empty()) throw ResultReadError(path + ": a folder without result.json");
    // Not a FIFO or a device: reading one waits for a writer, or never ends.
    std::error_code ec;
    if (std::filesystem::exists(path_, ec) && !std::filesystem::is_regular_file(path_, ec))
      throw ResultReadError(path_ + ": not a regular file");
    std::ifstream in(path_, std::ios::binary);
    if (!in) throw ResultReadError(path_ + ": cannot open the file");
    try {
      doc_ = json::parse(in);
    } catch (const json::exception& e) {  // a syntax error, or a number beyond double's range (1e400)
      throw ResultReadError(path_ + ": not valid JSON (" + e.what() + ")");
    }
    if (doc_.is_object() && doc_.contains("format") && doc_["format"].is_string())
      format_ = doc_["format"].get<std::string>();
    std::string names;
    for (const char* f : formats) {
      if (format_ == f) {
        checkVersion();
        return;
      }
      names += (names.empty() ? "" : " or ") + std::string(f);
    }
    throw ResultReadError(path_ + ": format: not a " + names + " file");
  }
  const json& doc() const { return doc_; }
  const std::string& path() const { return path_; }
  const std::string& format() const { return format_; }

  const json& at(const json& parent, const std::string& key, const std::string& where) const {
    if (!parent.is_object()) fail(where.empty() ? "(document)" : where.substr(0, where.size() - 1), "not an object");
    if (!parent.contains(key)) fail(where + key, "missing");
    return parent[key];
  }
  /// A finite number in [lo, hi], `what` naming the bound's meaning when it is not (a position farther than
  /// 1000 m from the origin, a force above 10^6 N: such values overflow the metrics' squares to inf).
  double bounded(const json& parent, const std::string& key, const std::string& where, double lo, double hi,
                 const std::string& what) const {
    const double v = number(parent, key, where);
    if (!(v >= lo && v <= hi)) fail(where + key, what);
    return v;
  }
  /// A position (m) within kFarthestPosition of the origin (result_io.hpp).
  Eigen::Vector3d position(const json& v, const std::string& field) const {
    const Eigen::Vector3d p = vector<3>(v, field);
    if (!(p.norm() <= kFarthestPosition)) fail(field, "farther than 10 km from the origin");
    return p;
  }
  static constexpr double kLargestForce = 1e6;  ///< N
  double number(const json& parent, const std::string& key, const std::string& where) const {
    const json& v = at(parent, key, where);
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(where + key, "not a finite number");
    return v.get<double>();
  }
  const json& array(const json& parent, const std::string& key, const std::string& where) const {
    const json& v = at(parent, key, where);
    if (!v.is_array()) fail(where + key, "not an array");
    return v;
  }
  /// An optional boolean (`fallback` when absent).
  bool flag(const json& parent, const std::string& key, const std::string& where, bool fallback) const {
    if (!parent.is_object()) fail(where.empty() ? "(document)" : where.substr(0, where.size() - 1), "not an object");
    if (!parent.contains(key)) return fallback;
    if (!parent[key].is_boolean()) fail(where + key, "not true or false");
    return parent[key].get<bool>();
  }
  /// An optional string (`fallback` when absent).
  std::string text(const json& parent, const std::string& key, const std::string& where, std::string fallback) const {
    if (!parent.is_object()) fail(where.empty() ? "(document)" : where.substr(0, where.size() - 1), "not an object");
    if (!parent.contains(key)) return fallback;
    if (!parent[key].is_string()) fail(where + key, "not a string");
    return parent[key].get<std::string>();
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vector(const json& v, const std::string& field) const {
    if (!v.is_array() || v.size() != N) fail(field, "not an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) fail(field, "not a finite number");
      out[i] = v[i].get<double>();
    }
    return out;
  }
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ResultReadError(path_ + ": " + field + ": " + what);
  }
 private:
  /// The files of both formats are at version 1 (the number 1, as render reads it too); a file without a
  /// version, a measurement written by hand, is read as version 1.
  void checkVersion() const {
    if (!doc_.contains("format_version")) return;
    const json& v = doc_["format_version"];
    if (!v.is_number() || v.get<double>() != 1.0) fail("format_version", "this program reads version 1");
  }

  std::string path_, format_;
  json doc_;
};

}  // namespace contactrod::detail

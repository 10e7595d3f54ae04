// Pre-checks of PLY and OFF files before assimp reads them: see ply_off_check.hpp for what assimp 5.2 does wrong.
#include "ply_off_check.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <vector>

#include "contactrod/meshes/triangle_mesh.hpp"

namespace contactrod::detail {

namespace {

// A PLY header longer than this is not a mesh header (assimp would read lines until end_header, forever).
constexpr std::size_t kMaxPlyHeaderBytes = std::size_t{1} << 20;

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/// Whitespace-separated tokens of one line, left to right.
class Tokens {
 public:
  Tokens(const char* begin, const char* end) : p_(begin), end_(end) {}
  bool next(std::string_view& out) {
    while (p_ < end_ && isBlank(*p_)) ++p_;
    if (p_ >= end_) return false;
    const char* start = p_;
    while (p_ < end_ && !isBlank(*p_)) ++p_;
    out = std::string_view(start, static_cast<std::size_t>(p_ - start));
    return true;
  }

 private:
  const char* p_;
  const char* end_;
};

/// The non-blank lines of a text, in order, with their 1-based line numbers.
class Lines {
 public:
  Lines(const char* begin, const char* end, std::size_t first_line_number)
      : p_(begin), end_(end), line_(first_line_number) {}
  /// Moves to the next line holding anything but white space; false at the end.
  bool next(const char*& begin, const char*& end, std::size_t& number) {
    while (p_ < end_) {
      const char* start = p_;
      const void* nl = std::memchr(p_, '\n', static_cast<std::size_t>(end_ - p_));
      const char* stop = nl ? static_cast<const char*>(nl) : end_;
      p_ = nl ? stop + 1 : end_;
      const std::size_t here = line_++;
      for (const char* c = start; c < stop; ++c)
        if (!isBlank(*c)) {
          begin = start;
          end = stop;
          number = here;
          return true;
        }
    }
    return false;
  }
  /// How many non-blank lines are left (does not move).
  std::uint64_t countRemaining() const {
    Lines copy = *this;
    const char *b, *e;
    std::size_t n;
    std::uint64_t count = 0;
    while (copy.next(b, e, n)) ++count;
    return count;
  }

 private:
  const char* p_;
  const char* end_;
  std::size_t line_;
};

/// A whole token as a signed integer.
bool parseInteger(std::string_view s, std::int64_t& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// A count from a header ("element vertex 8", OFF's "4 4 0"): digits only; saturates instead of overflowing.
bool parseCount(std::string_view s, std::uint64_t& out) {
  if (s.empty()) return false;
  out = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    const auto d = static_cast<std::uint64_t>(c - '0');
    out = out > (std::numeric_limits<std::uint64_t>::max() - d) / 10 ? std::numeric_limits<std::uint64_t>::max()
                                                                       : out * 10 + d;
  }
  return true;
}

std::string str(std::string_view s) { return std::string(s); }

// ---------------------------------------------------------------------------------------------------------------
// PLY
// ---------------------------------------------------------------------------------------------------------------

enum class PlyType { Invalid, Char, UChar, Short, UShort, Int, UInt, Float, Double };

/// The type names assimp 5.2 knows.
PlyType plyType(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::Char;
  if (s == "uchar" || s == "uint8") return PlyType::UChar;
  if (s == "short" || s == "int16") return PlyType::Short;
  if (s == "ushort" || s == "uint16") return PlyType::UShort;
  if (s == "int" || s == "int32") return PlyType::Int;
  if (s == "uint" || s == "uint32") return PlyType::UInt;
  if (s == "float" || s == "float32") return PlyType::Float;
  if (s == "double" || s == "float64" || s == "double64") return PlyType::Double;
  return PlyType::Invalid;
}

std::size_t plySize(PlyType t) {
  switch (t) {
    case PlyType::Char:
    case PlyType::UChar: return 1;
    case PlyType::Short:
    case PlyType::UShort: return 2;
    case PlyType::Int:
    case PlyType::UInt:
    case PlyType::Float: return 4;
    case PlyType::Double: return 8;
    case PlyType::Invalid: break;
  }
  return 0;
}

bool plyIsInteger(PlyType t) { return t != PlyType::Float && t != PlyType::Double && t != PlyType::Invalid; }

/// A binary value of type t at q (size plySize(t)), as a double (exact for every integer type).
double plyValue(const unsigned char* q, PlyType t, bool big_endian) {
  const std::size_t n = plySize(t);
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = big_endian ? i : n - 1 - i;
    bits = (bits << 8) | q[k];
  }
  switch (t) {
    case PlyType::Char: return static_cast<double>(static_cast<std::int8_t>(bits));
    case PlyType::UChar: return static_cast<double>(static_cast<std::uint8_t>(bits));
    case PlyType::Short: return static_cast<double>(static_cast<std::int16_t>(bits));
    case PlyType::UShort: return static_cast<double>(static_cast<std::uint16_t>(bits));
    case PlyType::Int: return static_cast<double>(static_cast<std::int32_t>(bits));
    case PlyType::UInt: return static_cast<double>(static_cast<std::uint32_t>(bits));
    case PlyType::Float: {
      const auto b32 = static_cast<std::uint32_t>(bits);
      float f;
      std::memcpy(&f, &b32, sizeof f);
      return static_cast<double>(f);
    }
    case PlyType::Double: {
      double d;
      std::memcpy(&d, &bits, sizeof d);
      return d;
    }
    case PlyType::Invalid: break;
  }
  return 0.0;
}

struct PlyProperty {
  bool list = false;
  PlyType count_type = PlyType::Invalid;
  PlyType type = PlyType::Invalid;
  std::string name;
  bool indices = false;  // the vertex index list of a face or triangle strip
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  bool faces() const { return name == "face" || name == "tristrips"; }
  bool vertices() const { return name == "vertex"; }
  std::string plural() const {
    if (name == "vertex") return "vertices";
    if (name == "face") return "faces";
    if (name == "tristrips") return "triangle strips";
    return "'" + name + "' elements";
  }
  std::string singular() const {
    if (name == "tristrips") return "triangle strip";
    return name;
  }
  /// Bytes of the smallest binary record (lists empty).
  std::size_t minRecordBytes() const {
    std::size_t n = 0;
    for (const auto& p : properties) n += p.list ? plySize(p.count_type) : plySize(p.type);
    return n;
  }
  bool fixedSize() const {
    for (const auto& p : properties)
      if (p.list) return false;
    return true;
  }
};

std::string numberText(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e18) return std::to_string(static_cast<long long>(v));
  std::ostringstream os;
  os << v;
  return os.str();
}

/// Whether `value` may be a vertex index of element e (a face or triangle strip).
bool indexOk(const PlyElement& e, double value, std::uint64_t num_vertices) {
  if (value >= 0.0 && value < static_cast<double>(num_vertices) && value == std::floor(value)) return true;
  return e.name == "tristrips" && value == -1.0;  // a strip restart
}

/// The message for a value that is not indexOk.
std::string indexProblem(const PlyElement& e, std::uint64_t record, double value, std::uint64_t num_vertices,
                         const std::string& where) {
  return e.singular() + " " + std::to_string(record) + " refers to vertex " + numberText(value) + " (the file has " +
         std::to_string(num_vertices) + " vertices" + where + ")";
}

std::string plyBinaryBody(const std::vector<PlyElement>& elements, std::uint64_t num_vertices,
                          const unsigned char* p, std::size_t left, bool big_endian) {
  std::string after = "the header";
  for (const auto& e : elements) {
    const std::size_t min_bytes = e.minRecordBytes();
    if (e.count > 0 && min_bytes == 0)
      return "the header's element '" + e.name + "' has " + std::to_string(e.count) + " records but no properties";
    if (e.count > 0 && e.count > left / min_bytes)
      return "the header declares " + std::to_string(e.count) + " " + e.plural() + " but the file holds at most " +
             std::to_string(left / min_bytes) + " (" + std::to_string(left) + " bytes follow " + after + ", " +
             std::to_string(min_bytes) + " or more per record)";
    after = "the " + e.plural();
    if (e.fixedSize()) {  // e.g. the vertices: one block, nothing to look at
      left -= static_cast<std::size_t>(e.count) * min_bytes;
      p += static_cast<std::size_t>(e.count) * min_bytes;
      continue;
    }
    for (std::uint64_t r = 0; r < e.count; ++r) {
      for (const auto& prop : e.properties) {
        auto cut = [&] {
          return "the file ends inside " + e.singular() + " " + std::to_string(r) + " of " + std::to_string(e.count) +
                 " (it is truncated or a count is wrong)";
        };
        if (!prop.list) {
          const std::size_t n = plySize(prop.type);
          if (left < n) return cut();
          p += n;
          left -= n;
          continue;
        }
        const std::size_t cn = plySize(prop.count_type);
        if (left < cn) return cut();
        const double count = plyValue(p, prop.count_type, big_endian);
        p += cn;
        left -= cn;
        if (count < 0)
          return e.singular() + " " + std::to_string(r) + " has a negative length (" + numberText(count) +
                 ") for its list '" + prop.name + "'";
        const std::size_t item = plySize(prop.type);
        if (count > static_cast<double>(left / item)) return cut();
        const auto n = static_cast<std::size_t>(count);
        if (prop.indices) {
          if (n == 0 && e.name == "face") return "face " + std::to_string(r) + " has no vertices";
          for (std::size_t k = 0; k < n; ++k) {
            const double v = plyValue(p + k * item, prop.type, big_endian);
            if (!indexOk(e, v, num_vertices)) return indexProblem(e, r, v, num_vertices, "");
          }
        }
        p += n * item;
        left -= n * item;
      }
    }
  }
  return "";
}

std::string plyAsciiBody(const std::vector<PlyElement>& elements, std::uint64_t num_vertices, Lines lines) {
  std::uint64_t remaining = lines.countRemaining();
  std::string after = "the header";
  for (const auto& e : elements) {
    if (e.count > remaining)
      return "the header declares " + std::to_string(e.count) + " " + e.plural() + " but the file holds at most " +
             std::to_string(remaining) + " (" + std::to_string(remaining) + " lines follow " + after + ")";
    remaining -= e.count;
    after = "the " + e.plural();
    const bool look = e.vertices() || e.faces();
    for (std::uint64_t r = 0; r < e.count; ++r) {
      const char *b = nullptr, *end = nullptr;
      std::size_t line = 0;
      lines.next(b, end, line);  // present: counted above
      if (!look) continue;
      auto at = [&] { return "; line " + std::to_string(line); };
      auto where = [&] { return " (line " + std::to_string(line) + ")"; };
      auto few = [&] {
        return e.singular() + " " + std::to_string(r) + where() + " has fewer values than the header's properties need";
      };
      Tokens tokens(b, end);
      std::string_view tok;
      for (const auto& prop : e.properties) {
        if (!tokens.next(tok)) return few();
        if (!prop.list) continue;
        std::int64_t count = 0;
        if (!parseInteger(tok, count) || count < 0)
          return e.singular() + " " + std::to_string(r) + where() + ": '" + str(tok) + "' is not a length for its list '" +
                 prop.name + "'";
        if (prop.indices && count == 0 && e.name == "face") {
          std::size_t extra = 0;
          while (tokens.next(tok)) ++extra;
          return "face " + std::to_string(r) + where() + " has no vertices" +
                 (extra > 0 ? " but its line holds " + std::to_string(extra) +
                                  " more values (do the header's element counts match the body?)"
                            : std::string());
        }
        for (std::int64_t k = 0; k < count; ++k) {
          if (!tokens.next(tok)) return few();
          if (!prop.indices) continue;
          std::int64_t v = 0;
          if (!parseInteger(tok, v))
            return e.singular() + " " + std::to_string(r) + where() + ": '" + str(tok) + "' is not a vertex index";
          if (!indexOk(e, static_cast<double>(v), num_vertices))
            return indexProblem(e, r, static_cast<double>(v), num_vertices, at());
        }
      }
    }
  }
  return "";
}

}  // namespace

std::string plyProblem(const std::string& bytes) {
  const char* const data = bytes.data();
  const std::size_t size = bytes.size();
  const std::size_t scan = std::min(size, kMaxPlyHeaderBytes);
  {
    Tokens first(data, data + std::min<std::size_t>(scan, 16));
    std::string_view magic;
    if (!first.next(magic) || (magic.substr(0, 3) != "ply" && magic.substr(0, 3) != "PLY")) return "";
  }
  // Header lines up to end_header.
  std::vector<PlyElement> elements;
  std::string format;
  std::size_t pos = 0, line_number = 0;
  bool ended = false;
  while (pos < scan) {
    const void* nl = std::memchr(data + pos, '\n', scan - pos);
    const std::size_t stop = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - data) : scan;
    if (!nl && scan < size) break;  // the line runs past the bound
    ++line_number;
    Tokens tokens(data + pos, data + stop);
    pos = nl ? stop + 1 : stop;
    std::string_view key;
    if (!tokens.next(key)) continue;
    if (key == "end_header") {
      ended = true;
      break;
    }
    const std::string where = " (line " + std::to_string(line_number) + ")";
    if (key == "format") {
      std::string_view f;
      tokens.next(f);
      format = str(f);
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        return "the PLY format '" + format + "'" + where +
               " is not ascii, binary_little_endian or binary_big_endian";
    } else if (key == "element") {
      PlyElement e;
      std::string_view name, count;
      if (!tokens.next(name) || !tokens.next(count) || !parseCount(count, e.count))
        return "the PLY header's element line" + where + " has no name or no count";
      e.name = str(name);
      if (e.count > std::numeric_limits<std::uint32_t>::max())
        return "the header declares " + std::to_string(e.count) + " " + e.plural() + ", more than " +
               std::to_string(std::numeric_limits<std::uint32_t>::max());
      if (e.vertices())
        for (const auto& other : elements)
          if (other.vertices()) return "the PLY header declares the element 'vertex' twice";
      elements.push_back(e);
    } else if (key == "property" && !elements.empty()) {
      PlyProperty p;
      std::string_view t, name;
      if (!tokens.next(t)) return "the PLY header's property line" + where + " is empty";
      if (t == "list") {
        std::string_view ct;
        p.list = true;
        if (!tokens.next(ct) || !tokens.next(t)) return "the PLY header's list property" + where + " has no types";
        p.count_type = plyType(ct);
        if (!plyIsInteger(p.count_type))
          return "the PLY header's list property" + where + " has the length type '" + str(ct) +
                 "', which is not an integer PLY type";
      }
      p.type = plyType(t);
      if (p.type == PlyType::Invalid)
        return "the PLY header's property" + where + " has the type '" + str(t) + "', which is not a PLY type";
      if (!tokens.next(name)) return "the PLY header's property" + where + " has no name";
      p.name = str(name);
      p.indices = p.list && elements.back().faces() && (p.name == "vertex_indices" || p.name == "vertex_index");
      elements.back().properties.push_back(p);
    }
    // comment, obj_info and anything else: ignored, as assimp does
  }
  if (!ended)
    return scan < size ? "the PLY header has no end_header in its first " + std::to_string(kMaxPlyHeaderBytes >> 20) +
                             " MiB"
                       : "the PLY header has no end_header";
  if (format.empty()) return "the PLY header has no format line";

  std::uint64_t num_vertices = 0;
  for (const auto& e : elements)
    if (e.vertices()) num_vertices = e.count;

  if (format == "ascii") return plyAsciiBody(elements, num_vertices, Lines(data + pos, data + size, line_number + 1));
  // Binary: the body starts after the end_header line's terminator (already skipped, "\n" or "\r\n").
  return plyBinaryBody(elements, num_vertices, reinterpret_cast<const unsigned char*>(data) + pos, size - pos,
                       format == "binary_big_endian");
}

// ---------------------------------------------------------------------------------------------------------------
// OFF
// ---------------------------------------------------------------------------------------------------------------

std::string offProblem(const std::string& bytes) {
  const char* const data = bytes.data();
  const std::size_t n = bytes.size();
  std::size_t pos = 0;
  // White space, line ends and '#' comment lines, as assimp 5.2 skips them between header tokens.
  auto skip = [&] {
    for (;;) {
      while (pos < n && (isBlank(data[pos]) || data[pos] == '\n')) ++pos;
      if (pos < n && data[pos] == '#') {
        while (pos < n && data[pos] != '\n') ++pos;
        continue;
      }
      return;
    }
  };
  // A number as assimp's strtoul10 reads it: leading digits (none gives 0).
  auto number = [&] {
    std::uint64_t v = 0;
    while (pos < n && data[pos] >= '0' && data[pos] <= '9') {
      const auto d = static_cast<std::uint64_t>(data[pos] - '0');
      v = v > (std::numeric_limits<std::uint64_t>::max() - d) / 10 ? std::numeric_limits<std::uint64_t>::max() : v * 10 + d;
      ++pos;
    }
    return v;
  };
  // The header, read the way assimp 5.2 reads it: [ST][C][N][4][n]OFF, an optional dimension, then the counts
  // (the keyword may be missing).
  skip();
  bool has_dimension = false;
  if (pos + 2 < n && data[pos] == 'S' && data[pos + 1] == 'T') pos += 2;
  if (pos + 1 < n && data[pos] == 'C') ++pos;
  if (pos + 1 < n && data[pos] == 'N') ++pos;
  if (pos + 1 < n && data[pos] == '4') ++pos;
  if (pos + 1 < n && data[pos] == 'n') {
    has_dimension = true;
    ++pos;
  }
  if (pos + 3 < n && std::memcmp(data + pos, "OFF", 3) == 0) {
    pos += 3;
    skip();
  } else {
    skip();
    if (pos + 1 >= n || data[pos] < '0' || data[pos] > '9') return "";  // assimp: "OFF: Header is invalid"
  }
  if (has_dimension) {
    const std::uint64_t dimensions = number();
    skip();
    if (dimensions > 3) return "";  // assimp rejects it
  }
  skip();
  const std::uint64_t num_vertices = number();
  skip();
  const std::uint64_t num_faces = number();
  skip();
  number();  // edges
  skip();
  if (num_vertices == 0 || num_faces == 0) return "";  // assimp: "There are no valid vertices / faces"

  // The line number where the body starts.
  std::size_t line_number = 1;
  for (std::size_t i = 0; i < pos; ++i)
    if (data[i] == '\n') ++line_number;
  Lines lines(data + pos, data + n, line_number);
  const std::uint64_t available = lines.countRemaining();
  if (num_vertices > available || num_faces > available - num_vertices)
    return "the header declares " + std::to_string(num_vertices) + " vertices and " + std::to_string(num_faces) +
           " faces but only " + std::to_string(available) + " lines follow the header";
  const char *b = nullptr, *e = nullptr;
  std::size_t line = 0;
  for (std::uint64_t v = 0; v < num_vertices; ++v) lines.next(b, e, line);
  for (std::uint64_t f = 0; f < num_faces; ++f) {
    lines.next(b, e, line);
    auto where = [&] { return " (line " + std::to_string(line) + ")"; };
    Tokens tokens(b, e);
    std::string_view tok;
    tokens.next(tok);
    // assimp reads the leading digits of the first value as the vertex count and skips a face with 0 or more
    // than 9 vertices; those are not looked at here either.
    std::uint64_t count = 0;
    for (char c : tok) {
      if (c < '0' || c > '9') break;
      count = std::min<std::uint64_t>(count * 10 + static_cast<std::uint64_t>(c - '0'), 1000);
    }
    if (count == 0 || count > 9) continue;
    for (std::uint64_t k = 0; k < count; ++k) {
      if (!tokens.next(tok))
        return "face " + std::to_string(f) + where() + " lists " + std::to_string(count) + " vertices but holds only " +
               std::to_string(k) + " indices";
      std::int64_t idx = 0;
      if (!parseInteger(tok, idx))
        return "face " + std::to_string(f) + where() + ": '" + str(tok) + "' is not a vertex index";
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= num_vertices)
        return "face " + std::to_string(f) + " refers to vertex " + std::to_string(idx) + " (the file has " +
               std::to_string(num_vertices) + " vertices; line " + std::to_string(line) + ")";
    }
  }
  return "";
}

void checkPlyOrOffFile(const std::string& path, const std::string& lower_extension) {
  if (lower_extension != ".ply" && lower_extension != ".off") return;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshError(path, "cannot open the file");
  in.seekg(0, std::ios::end);
  const std::streamoff length = in.tellg();
  in.seekg(0, std::ios::beg);
  if (length < 0) throw MeshError(path, "cannot read the file");
  std::string bytes(static_cast<std::size_t>(length), '\0');
  if (!in.read(bytes.data(), length)) throw MeshError(path, "cannot read the file");
  const std::string problem = lower_extension == ".ply" ? plyProblem(bytes) : offProblem(bytes);
  if (!problem.empty()) throw MeshError(path, problem);
}

}  // namespace contactrod::detail

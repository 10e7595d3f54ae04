// A small reader for VTK XML PolyData (.vtp), what VMTK and SimVascular write: tinyxml2 for the XML, zlib for
// vtkZLibDataCompressor blocks. Supports ascii, base64 "binary" and raw "appended" arrays, UInt32 and UInt64
// headers, little-endian files. Polygons with more than 3 corners are split into fans.
#include <tinyxml2.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "contactrod/meshes/triangle_mesh.hpp"

namespace contactrod {

namespace {

using Bytes = std::vector<unsigned char>;

class VtpReader {
 public:
  explicit VtpReader(std::string path) : path_(std::move(path)) {}

  TriangleMesh read() {
    std::ifstream in(path_, std::ios::binary);
    if (!in) fail("cannot open the file");
    file_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    const std::string xml = xmlPart();
    tinyxml2::XMLDocument doc;
    if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
      fail(std::string("not a VTK XML file (") + doc.ErrorStr() + ")");
    const tinyxml2::XMLElement* piece = polyDataPiece(doc);
    const std::int64_t n_points = piece->Int64Attribute("NumberOfPoints", -1);
    const std::int64_t n_polys = piece->Int64Attribute("NumberOfPolys", 0);
    if (n_points <= 0) fail("the piece has no points");
    if (n_polys <= 0) fail("the piece has no polygons (NumberOfPolys = 0)");

    const tinyxml2::XMLElement* points = piece->FirstChildElement("Points");
    const tinyxml2::XMLElement* coords = points ? points->FirstChildElement("DataArray") : nullptr;
    if (!coords) fail("no <Points><DataArray>");
    if (coords->IntAttribute("NumberOfComponents", 1) != 3) fail("points must have 3 components");
    const std::vector<double> xyz = values(coords, static_cast<std::size_t>(3 * n_points));

    const tinyxml2::XMLElement* polys = piece->FirstChildElement("Polys");
    if (!polys) fail("no <Polys>");
    const tinyxml2::XMLElement *conn = nullptr, *offs = nullptr;
    for (const auto* a = polys->FirstChildElement("DataArray"); a; a = a->NextSiblingElement("DataArray")) {
      const char* name = a->Attribute("Name");
      if (name && std::string(name) == "connectivity") conn = a;
      if (name && std::string(name) == "offsets") offs = a;
    }
    if (!conn || !offs) fail("<Polys> needs 'connectivity' and 'offsets' arrays");
    const std::vector<double> offsets = values(offs, static_cast<std::size_t>(n_polys));
    const std::size_t n_conn = offsets.empty() ? 0 : static_cast<std::size_t>(offsets.back());
    return triangles(xyz, n_points, offsets, values(conn, n_conn));
  }

 private:
  /// The file up to its appended section, closed as a document: the appended section is raw binary, which no
  /// XML parser accepts (its start, past the '_' marker, is kept in appended_).
  std::string xmlPart() {
    const std::size_t app = file_.find("<AppendedData");
    if (app == std::string::npos) return file_;
    const std::size_t close = file_.find('>', app);
    if (close == std::string::npos) fail("truncated <AppendedData> element");
    const std::string tag = file_.substr(app, close - app);
    if (tag.find("\"raw\"") == std::string::npos) fail("only raw encoding of <AppendedData> is supported");
    const std::size_t underscore = file_.find('_', close);
    if (underscore == std::string::npos) fail("<AppendedData> has no '_' marker");
    appended_ = underscore + 1;
    return file_.substr(0, app) + "</VTKFile>";
  }

  /// The <PolyData><Piece> of a little-endian PolyData file, with its header size and compressor read.
  const tinyxml2::XMLElement* polyDataPiece(const tinyxml2::XMLDocument& doc) {
    const tinyxml2::XMLElement* root = doc.FirstChildElement("VTKFile");
    if (!root) fail("no <VTKFile> element");
    const char* type = root->Attribute("type");
    if (!type || std::string(type) != "PolyData") fail("not PolyData (type='" + std::string(type ? type : "") + "')");
    const char* order = root->Attribute("byte_order");
    if (order && std::string(order) != "LittleEndian") fail("only little-endian files are supported");
    const char* header = root->Attribute("header_type");
    header_size_ = header && std::string(header) == "UInt64" ? 8 : 4;
    const char* compressor = root->Attribute("compressor");
    if (compressor) {
      if (std::string(compressor) != "vtkZLibDataCompressor") fail("unsupported compressor '" + std::string(compressor) + "'");
      compressed_ = true;
    }
    const tinyxml2::XMLElement* piece = root->FirstChildElement("PolyData");
    piece = piece ? piece->FirstChildElement("Piece") : nullptr;
    if (!piece) fail("no <PolyData><Piece> element");
    return piece;
  }

  /// The mesh of the points and polygons (each split into a fan of triangles from its first corner).
  TriangleMesh triangles(const std::vector<double>& xyz, std::int64_t n_points, const std::vector<double>& offsets,
                         const std::vector<double>& connectivity) const {
    TriangleMesh mesh;
    for (std::int64_t i = 0; i < n_points; ++i)
      mesh.vertices.emplace_back(xyz[static_cast<std::size_t>(3 * i)], xyz[static_cast<std::size_t>(3 * i + 1)],
                                 xyz[static_cast<std::size_t>(3 * i + 2)]);
    std::size_t begin = 0;
    for (double o : offsets) {
      const auto end = static_cast<std::size_t>(o);
      if (end < begin || end > connectivity.size()) fail("polygon offsets are not increasing");
      for (std::size_t k = begin + 1; k + 1 < end; ++k) {
        std::array<int, 3> f{static_cast<int>(connectivity[begin]), static_cast<int>(connectivity[k]),
                             static_cast<int>(connectivity[k + 1])};
        for (int idx : f)
          if (idx < 0 || idx >= n_points) fail("a polygon refers to point " + std::to_string(idx) + ", which does not exist");
        mesh.triangles.push_back(f);
      }
      begin = end;
    }
    return mesh;
  }

  [[noreturn]] void fail(const std::string& why) const { throw MeshError(path_, "VTP: " + why); }

  std::uint64_t readHeader(const unsigned char* p) const {
    if (header_size_ == 8) {
      std::uint64_t v;
      std::memcpy(&v, p, 8);
      return v;
    }
    std::uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
  }

  static Bytes base64(const char* text, std::size_t length) {
    static const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    Bytes out;
    std::uint32_t acc = 0;
    int bits = 0;
    for (std::size_t i = 0; i < length; ++i) {
      const char c = text[i];
      if (c == '=') break;
      const std::size_t v = alphabet.find(c);
      if (v == std::string::npos) continue;  // whitespace
      acc = (acc << 6) | static_cast<std::uint32_t>(v);
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out.push_back(static_cast<unsigned char>((acc >> bits) & 0xFFu));
      }
    }
    return out;
  }

  /// Decompresses the zlib blocks described by `header` (already decoded) from `data`.
  Bytes inflateBlocks(const Bytes& header, const unsigned char* data, std::size_t available) const {
    const std::uint64_t blocks = readHeader(header.data());
    const std::uint64_t block_size = readHeader(header.data() + header_size_);
    const std::uint64_t last_size = readHeader(header.data() + 2 * header_size_);
    if (header.size() < (3 + blocks) * header_size_) fail("truncated compression header");
    Bytes out;
    std::size_t at = 0;
    for (std::uint64_t b = 0; b < blocks; ++b) {
      const std::uint64_t csize = readHeader(header.data() + (3 + b) * header_size_);
      const std::uint64_t usize = (b + 1 == blocks && last_size != 0) ? last_size : block_size;
      if (at + csize > available) fail("truncated compressed data");
      const std::size_t start = out.size();
      out.resize(start + usize);
      uLongf dest = static_cast<uLongf>(usize);
      if (uncompress(out.data() + start, &dest, data + at, static_cast<uLong>(csize)) != Z_OK || dest != usize)
        fail("corrupt zlib block");
      at += csize;
    }
    return out;
  }

  /// The raw bytes of a binary or appended array.
  Bytes arrayBytes(const tinyxml2::XMLElement* a, const std::string& format) const {
    if (format == "appended") {
      if (appended_ == std::string::npos) fail("array is 'appended' but the file has no <AppendedData>");
      const std::size_t at = appended_ + static_cast<std::size_t>(a->Int64Attribute("offset", 0));
      if (at + header_size_ > file_.size()) fail("appended offset past the end of the file");
      const auto* p = reinterpret_cast<const unsigned char*>(file_.data()) + at;
      const std::size_t available = file_.size() - at;
      if (!compressed_) {
        const std::uint64_t n = readHeader(p);
        if (header_size_ + n > available) fail("truncated appended data");
        return Bytes(p + header_size_, p + header_size_ + n);
      }
      Bytes first(p, p + 3 * header_size_);
      const std::uint64_t blocks = readHeader(first.data());
      const std::size_t hlen = (3 + blocks) * header_size_;
      if (hlen > available) fail("truncated compression header");
      return inflateBlocks(Bytes(p, p + hlen), p + hlen, available - hlen);
    }
    // base64 inline
    const char* text = a->GetText();
    if (!text) fail("empty binary array");
    std::string t(text);
    t.erase(std::remove_if(t.begin(), t.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); }), t.end());
    if (!compressed_) {
      const Bytes all = base64(t.data(), t.size());
      if (all.size() < header_size_) fail("truncated binary array");
      const std::uint64_t n = readHeader(all.data());
      if (header_size_ + n > all.size()) fail("truncated binary array");
      return Bytes(all.begin() + static_cast<long>(header_size_), all.begin() + static_cast<long>(header_size_ + n));
    }
    // The header and the data are encoded separately.
    const std::size_t probe = 4 * ((3 * header_size_ + 2) / 3);
    if (t.size() < probe) fail("truncated binary array");
    const Bytes first = base64(t.data(), probe);
    const std::uint64_t blocks = readHeader(first.data());
    const std::size_t hlen = (3 + blocks) * header_size_;
    const std::size_t hchars = 4 * ((hlen + 2) / 3);
    if (t.size() < hchars) fail("truncated binary array");
    const Bytes header = base64(t.data(), hchars);
    const Bytes data = base64(t.data() + hchars, t.size() - hchars);
    return inflateBlocks(header, data.data(), data.size());
  }

  std::vector<double> values(const tinyxml2::XMLElement* a, std::size_t count) const {
    const char* type_attr = a->Attribute("type");
    const char* format_attr = a->Attribute("format");
    const std::string type = type_attr ? type_attr : "", format = format_attr ? format_attr : "ascii";
    std::vector<double> out;
    out.reserve(count);
    if (format == "ascii") {
      // Word by word, each read whole as a finite number: a stream's `>> double` stops at a word it cannot
      // read (`nan`) as at the end, swallows part of it (`-x`), or all of an out-of-range one (`1e400`).
      const std::string name = a->Attribute("Name") ? a->Attribute("Name")
                                                    : (a->Parent() && a->Parent()->ToElement()
                                                           ? std::string(a->Parent()->ToElement()->Name())
                                                           : std::string());
      std::istringstream in(a->GetText() ? a->GetText() : "");
      std::string word;
      while (out.size() < count && in >> word) {
        errno = 0;
        char* end = nullptr;
        const double v = std::strtod(word.c_str(), &end);
        if (end != word.c_str() + word.size() || errno == ERANGE || !std::isfinite(v))
          fail("array '" + name + "': value " + std::to_string(out.size() + 1) + " ('" + word.substr(0, 40) +
               "') is not a finite number");
        out.push_back(v);
      }
      if (out.size() != count)
        fail("array '" + name + "' has too few values (" + std::to_string(out.size()) + " of " +
             std::to_string(count) + ")");
      return out;
    }
    if (format != "binary" && format != "appended") fail("unknown array format '" + format + "'");
    const Bytes bytes = arrayBytes(a, format);
    const std::size_t width = type == "Float64" || type == "Int64" || type == "UInt64" ? 8
                              : type == "Float32" || type == "Int32" || type == "UInt32" ? 4
                                                                                          : 0;
    if (width == 0) fail("unsupported array type '" + type + "'");
    if (bytes.size() < count * width) fail("array holds " + std::to_string(bytes.size() / width) + " values, " +
                                           std::to_string(count) + " expected");
    for (std::size_t i = 0; i < count; ++i) {
      const unsigned char* p = bytes.data() + i * width;
      if (type == "Float32") { float v; std::memcpy(&v, p, 4); out.push_back(static_cast<double>(v)); }
      else if (type == "Float64") { double v; std::memcpy(&v, p, 8); out.push_back(v); }
      else if (type == "Int32") { std::int32_t v; std::memcpy(&v, p, 4); out.push_back(static_cast<double>(v)); }
      else if (type == "UInt32") { std::uint32_t v; std::memcpy(&v, p, 4); out.push_back(static_cast<double>(v)); }
      else if (type == "Int64") { std::int64_t v; std::memcpy(&v, p, 8); out.push_back(static_cast<double>(v)); }
      else { std::uint64_t v; std::memcpy(&v, p, 8); out.push_back(static_cast<double>(v)); }
    }
    return out;
  }

  std::string path_, file_;
  std::size_t appended_ = std::string::npos;
  std::size_t header_size_ = 4;
  bool compressed_ = false;
};

}  // namespace

TriangleMesh readVtp(const std::string& path) { return VtpReader(path).read(); }

}  // namespace contactrod

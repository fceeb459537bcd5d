// PCD and PLY header checks (file_checks.h): the formats as PCL's readers parse them, so that
// what reaches them is read the way these checks read it.
#include "file_checks.h"

#include "atomic_file.h"  // detail::quoted

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>

#include <algorithm>
#include <cerrno>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace pss {
namespace io {
namespace {

using detail::quoted;

std::string hexByte(unsigned char u) {
  char b[3];
  std::snprintf(b, sizeof b, "%02x", u);
  return b;
}

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

bool parseNumber(const std::string& s, double& value) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  value = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

bool parseCount(const std::string& s, std::uint64_t& value) {
  if (s.empty() || !std::isdigit(static_cast<unsigned char>(s[0]))) return false;
  char* end = nullptr;
  errno = 0;
  value = std::strtoull(s.c_str(), &end, 10);
  return errno == 0 && end == s.c_str() + s.size();
}

// getline that also strips a Windows line end.
bool readLine(std::istream& in, std::string& line) {
  if (!std::getline(in, line)) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

bool isBlankOrComment(const std::string& line) {
  for (char c : line) {
    if (c == '#') return true;
    if (!std::isspace(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// Counts data lines of an ascii body and checks that each has \a values numbers.
// Stops after \a expected lines. Throws IOError on the first bad line.
std::uint64_t checkAsciiBody(std::istream& in, std::uint64_t expected, std::size_t values, const std::string& fn,
                             const std::string& path, const std::string& what) {
  std::string line;
  std::uint64_t n = 0;
  while (n < expected && readLine(in, line)) {
    if (isBlankOrComment(line)) continue;
    const std::vector<std::string> t = tokens(line);
    ++n;
    if (values > 0 && t.size() < values && in.peek() == std::char_traits<char>::eof())
      throw IOError(fn + ": " + quoted(path) + " is truncated: " + what + " " + std::to_string(n) + " of " +
                    std::to_string(expected) + " is cut off after " + std::to_string(t.size()) + " of " +
                    std::to_string(values) + " values");
    if (values > 0 && t.size() != values)
      throw IOError(fn + ": " + quoted(path) + " is malformed: " + what + " " + std::to_string(n) + " has " +
                    std::to_string(t.size()) + " values, expected " + std::to_string(values));
    for (const std::string& s : t) {
      double v;
      if (!parseNumber(s, v))
        throw IOError(fn + ": " + quoted(path) + " is malformed: " + what + " " + std::to_string(n) +
                      " has the non-numeric value '" + s + "'");
    }
  }
  return n;
}

// ---------------------------------------------------------------------------------------
// PCD header check (the format of PCL's pcd_io, v0.6 and v0.7)

struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<std::uint64_t> sizes, counts;
  std::uint64_t width = 0, height = 1, points = 0;
  bool has_width = false, has_points = false;
  std::string data;
  std::uint64_t point_size = 0;
  std::uint64_t values_per_point = 0;
};

// Opens \a path for the header checks of loadCloud and returns its size in bytes.
std::uint64_t openForCheck(const std::string& fn, const std::string& path, std::ifstream& in) {
  in.open(path, std::ios::binary);
  if (!in) throw IOError(fn + ": cannot open " + quoted(path) + ": " + std::strerror(errno));
  std::error_code size_error;
  const std::uint64_t file_size = fs::file_size(path, size_error);
  if (size_error) throw IOError(fn + ": cannot read the size of " + quoted(path) + ": " + size_error.message());
  return file_size;
}

// PCL's header reader does not stop at DATA: it goes on reading lines, skips empty ones and
// comments, and takes any line that starts with a header key for a header line (which then
// replaces the fields, sizes or counts read before), until another line. A binary body whose
// first bytes spell a key ("COLUMNS...") so resizes the fields to the tokens of binary data.
// Refuse such files: read the lines after DATA as PCL does.
template <typename Bad>
void checkAfterData(const std::string& path, std::streamoff data_offset, const Bad& bad) {
  if (data_offset < 0) return;
  std::ifstream in(path, std::ios::binary);
  in.seekg(data_offset);
  static const char* const keys[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT",
                                     "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  std::string line;
  for (int n = 0; n < 1 << 20 && std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::istringstream ss(line);
    std::string first;
    ss >> first;
    if (first.compare(0, 1, "#") == 0) continue;
    for (const char* k : keys)
      if (first.compare(0, std::strlen(k), k) == 0)
        throw bad("the data after DATA begins with the header key " + std::string(k) +
                  ", which PCL's reader would take for a header line");
    return;
  }
}

void checkPcd(const std::string& path, std::uint64_t& declared_points) {
  const std::string fn = "pss::io::loadCloud";
  std::ifstream in;
  const std::uint64_t file_size = openForCheck(fn, path, in);
  PcdHeader h;
  std::string line;
  bool data_seen = false;
  bool any_key = false;
  int line_no = 0;
  const auto bad = [&](const std::string& msg) {
    return IOError(fn + ": " + quoted(path) + " is not a valid PCD file: " + msg);
  };
  // The header keys in the order the format prescribes (PCL's reader keeps state from line to
  // line: a repeated or reordered key can leave its fields, sizes and counts disagreeing).
  // WIDTH, HEIGHT, VIEWPOINT and POINTS may come in any order among themselves.
  const std::vector<std::pair<std::string, int>> ranks = {{"VERSION", 0}, {"FIELDS", 1}, {"SIZE", 2},
                                                          {"TYPE", 3},    {"COUNT", 4},  {"WIDTH", 5},
                                                          {"HEIGHT", 5},  {"VIEWPOINT", 5}, {"POINTS", 5},
                                                          {"DATA", 6}};
  int last_rank = 0;
  std::string last_key;
  std::vector<std::string> seen;
  while (readLine(in, line)) {
    ++line_no;
    // PCL's reader crashes (a null read) on an empty or blank header line; refuse it here.
    if (line.find_first_not_of(" \t\r\n\v\f") == std::string::npos)
      throw bad("header line " + std::to_string(line_no) + " is empty");
    if (isBlankOrComment(line)) continue;
    // PCL splits header lines at spaces, tabs and carriage returns only, and reads their numbers
    // with a stream that splits at any white space: other control bytes (or bytes outside ASCII)
    // would make the two disagree. Real headers are plain ASCII (comments may hold anything).
    for (const char c : line) {
      const unsigned char u = static_cast<unsigned char>(c);
      if ((u < 0x20 && c != '\t' && c != '\r') || u >= 0x7f)
        throw bad("header line " + std::to_string(line_no) + " has the byte 0x" + hexByte(u) +
                  " (a header is plain ASCII text)");
    }
    const std::vector<std::string> t = tokens(line);
    const std::string key = t[0];
    const std::vector<std::string> args(t.begin() + 1, t.end());
    const auto count = [&](std::uint64_t& v) {
      if (args.size() != 1 || !parseCount(args[0], v))
        throw bad(key + " must be a non-negative integer (line " + std::to_string(line_no) + ": '" + line + "')");
    };
    const std::string canonical = key == "COLUMNS" ? "FIELDS" : key;
    const auto at = std::find_if(ranks.begin(), ranks.end(), [&](const auto& r) { return r.first == canonical; });
    if (at != ranks.end()) {
      if (std::find(seen.begin(), seen.end(), canonical) != seen.end())
        throw bad(key + " appears twice (line " + std::to_string(line_no) + ")");
      if (at->second < last_rank)
        throw bad(key + " comes after " + last_key + " (line " + std::to_string(line_no) +
                  "; the header order is VERSION FIELDS SIZE TYPE COUNT WIDTH HEIGHT VIEWPOINT POINTS DATA)");
      seen.push_back(canonical);
      last_rank = at->second;
      last_key = key;
    }
    if (key == "VERSION") {
    } else if (key == "VIEWPOINT") {
      double v;
      if (args.size() != 7 || !std::all_of(args.begin(), args.end(), [&](const std::string& a) { return parseNumber(a, v); }))
        throw bad("VIEWPOINT needs 7 numbers, tx ty tz qw qx qy qz (line " + std::to_string(line_no) + ")");
    } else if (key == "FIELDS" || key == "COLUMNS") {
      h.fields = args;
    } else if (key == "SIZE" || key == "COUNT") {
      std::vector<std::uint64_t>& dst = key == "SIZE" ? h.sizes : h.counts;
      dst.clear();
      for (const std::string& a : args) {
        std::uint64_t v;
        if (!parseCount(a, v) || v == 0) throw bad(key + " has the invalid entry '" + a + "'");
        dst.push_back(v);
      }
    } else if (key == "TYPE") {
      for (const std::string& a : args)
        if (a != "F" && a != "I" && a != "U") throw bad("TYPE has the invalid entry '" + a + "' (expected F, I or U)");
    } else if (key == "WIDTH") {
      count(h.width);
      h.has_width = true;
    } else if (key == "HEIGHT") {
      count(h.height);
    } else if (key == "POINTS") {
      count(h.points);
      h.has_points = true;
    } else if (key == "DATA") {
      // Lower case, as PCL's reader matches it (it reads "BINARY" as ascii).
      if (args.size() != 1) throw bad("DATA needs one of ascii, binary, binary_compressed");
      h.data = args[0];
      data_seen = true;
      break;
    } else {
      if (!any_key) throw bad("no PCD header (first line '" + line.substr(0, 40) + "')");
      throw bad("unknown header line " + std::to_string(line_no) + " '" + line.substr(0, 40) + "'");
    }
    any_key = true;
  }
  if (!any_key) throw bad(file_size == 0 ? "the file is empty" : "no PCD header");
  if (!data_seen) throw bad("the header has no DATA line (truncated header?)");
  if (h.fields.empty()) throw bad("the header has no FIELDS");
  if (h.sizes.size() != h.fields.size())
    throw bad("SIZE has " + std::to_string(h.sizes.size()) + " entries but FIELDS has " + std::to_string(h.fields.size()));
  if (h.counts.empty()) h.counts.assign(h.fields.size(), 1);
  if (h.counts.size() != h.fields.size())
    throw bad("COUNT has " + std::to_string(h.counts.size()) + " entries but FIELDS has " + std::to_string(h.fields.size()));
  if (!h.has_width) throw bad("the header has no WIDTH");
  // PCL keeps WIDTH and HEIGHT as 32-bit; larger values (or sizes whose products wrap around
  // 64 bits) would pass the size checks below and reach PCL's reader.
  constexpr std::uint64_t kMax32 = 0xffffffffu;
  if (h.width > kMax32 || h.height > kMax32) throw bad("WIDTH or HEIGHT is larger than 2^32 - 1");
  if (!h.has_points) h.points = h.width * h.height;
  if (h.width * h.height != h.points)
    throw bad("WIDTH x HEIGHT (" + std::to_string(h.width) + " x " + std::to_string(h.height) + ") does not match POINTS (" +
              std::to_string(h.points) + ")");
  // PCL's reader reads sizes and counts as int and adds up the point size in int.
  constexpr std::uint64_t kMaxInt = 0x7fffffffu;
  for (std::size_t k = 0; k < h.fields.size(); ++k) {
    if (h.sizes[k] != 1 && h.sizes[k] != 2 && h.sizes[k] != 4 && h.sizes[k] != 8)
      throw bad("SIZE of field '" + h.fields[k] + "' is " + std::to_string(h.sizes[k]) + " (expected 1, 2, 4 or 8)");
    if (h.counts[k] > kMaxInt) throw bad("COUNT of field '" + h.fields[k] + "' is too large");
    h.point_size += h.sizes[k] * h.counts[k];
    h.values_per_point += h.counts[k];
  }
  std::uint64_t total_bytes = 0;
  if (h.point_size > kMaxInt) throw bad("the point size (" + std::to_string(h.point_size) + " bytes) is too large");
  if (__builtin_mul_overflow(h.points, h.point_size, &total_bytes))
    throw bad("POINTS x point size does not fit in 64 bits");
  declared_points = h.points;
  const std::streamoff data_offset = in.tellg();
  checkAfterData(path, data_offset, bad);
  const std::uint64_t body = data_offset < 0 ? 0 : file_size - static_cast<std::uint64_t>(data_offset);
  if (h.data == "ascii") {
    const std::uint64_t n = checkAsciiBody(in, h.points, h.values_per_point, fn, path, "point");
    if (n < h.points)
      throw IOError(fn + ": " + quoted(path) + " is truncated: the header declares " + std::to_string(h.points) +
                    " points but the file has " + std::to_string(n) + " data lines");
    // A POINTS smaller than the data is a wrong count too (PCL would drop the rest silently).
    std::string rest;
    while (readLine(in, rest))
      if (!isBlankOrComment(rest))
        throw IOError(fn + ": " + quoted(path) + " is malformed: the header declares " + std::to_string(h.points) +
                      " points but the file has more data lines");
  } else if (h.data == "binary") {
    if (body < h.points * h.point_size)
      throw IOError(fn + ": " + quoted(path) + " is truncated: the header declares " + std::to_string(h.points) +
                    " points of " + std::to_string(h.point_size) + " bytes (" + std::to_string(h.points * h.point_size) +
                    " bytes) but the file has " + std::to_string(body) + " bytes of data");
  } else if (h.data == "binary_compressed") {
    if (h.points == 0) return;
    std::uint32_t sizes[2] = {0, 0};
    if (body < 8 || !in.read(reinterpret_cast<char*>(sizes), 8))
      throw IOError(fn + ": " + quoted(path) + " is truncated: no compressed data block after the header");
    if (sizes[1] != h.points * h.point_size)
      throw IOError(fn + ": " + quoted(path) + " is malformed: the compressed block unpacks to " + std::to_string(sizes[1]) +
                    " bytes but POINTS x point size is " + std::to_string(h.points * h.point_size));
    if (body - 8 < sizes[0])
      throw IOError(fn + ": " + quoted(path) + " is truncated: the compressed block has " + std::to_string(sizes[0]) +
                    " bytes but the file holds only " + std::to_string(body - 8));
    // An LZF block unpacks to at most 88 times its size (a 3-byte back reference copies 264 bytes).
    if (static_cast<std::uint64_t>(sizes[1]) > 88 * static_cast<std::uint64_t>(sizes[0]) + 8)
      throw IOError(fn + ": " + quoted(path) + " is malformed: a compressed block of " + std::to_string(sizes[0]) +
                    " bytes cannot unpack to " + std::to_string(sizes[1]));
  } else {
    throw bad("DATA '" + h.data + "' is not ascii, binary or binary_compressed");
  }
}

// ---------------------------------------------------------------------------------------
// PLY header check

std::uint64_t plyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::uint64_t scalar_bytes = 0;
  std::size_t scalars = 0;
  bool has_list = false;
  std::uint64_t list_count_bytes = 0;  ///< bytes of the count of every list property
  std::size_t lists = 0;
};

void checkPly(const std::string& path, std::uint64_t& declared_points, std::uint64_t& grid_points) {
  const std::string fn = "pss::io::loadCloud";
  std::ifstream in;
  const std::uint64_t file_size = openForCheck(fn, path, in);
  const auto bad = [&](const std::string& msg) {
    return IOError(fn + ": " + quoted(path) + " is not a valid PLY file: " + msg);
  };
  std::string line;
  if (!readLine(in, line) || tokens(line) != std::vector<std::string>{"ply"})
    throw bad(file_size == 0 ? "the file is empty" : "it does not start with 'ply'");
  std::string format;
  std::vector<PlyElement> elements;
  bool ended = false;
  int line_no = 1;
  while (readLine(in, line)) {
    ++line_no;
    const std::vector<std::string> t = tokens(line);
    // PCL's PLY parser reads header lines otherwise than a whitespace split does (a blank line,
    // control bytes, "end_header" with more on its line): refuse what the two would disagree on.
    if (t.empty()) throw bad("header line " + std::to_string(line_no) + " is empty");
    // Control bytes anywhere (PCL's obj_info handler splits at spaces and tabs only and asserts
    // on what its parser let through), bytes outside ASCII except in comments.
    const bool comment = t[0] == "comment" || t[0] == "obj_info";
    for (const char c : line) {
      const unsigned char u = static_cast<unsigned char>(c);
      if ((u < 0x20 && c != '\t') || u == 0x7f || (u > 0x7f && !comment))
        throw bad("header line " + std::to_string(line_no) + " has the byte 0x" + hexByte(u) +
                  " (a header is plain ASCII text)");
    }
    if (comment) continue;
    if (t[0] == "end_header") {
      if (t.size() != 1) throw bad("the end_header line has more on it: '" + line.substr(0, 40) + "'");
      ended = true;
      break;
    }
    if (t[0] == "format") {
      if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian"))
        throw bad("unknown format line '" + line + "'");
      format = t[1];
    } else if (t[0] == "element") {
      PlyElement e;
      if (t.size() != 3 || !parseCount(t[2], e.count)) throw bad("bad element line " + std::to_string(line_no) + " '" + line + "'");
      if (e.count > 0xffffffffu) throw bad("element '" + t[1] + "' has more than 2^32 - 1 entries");
      e.name = t[1];
      elements.push_back(e);
    } else if (t[0] == "property") {
      if (elements.empty()) throw bad("property before any element (line " + std::to_string(line_no) + ")");
      PlyElement& e = elements.back();
      if (t.size() == 5 && t[1] == "list") {
        if (plyTypeSize(t[2]) == 0 || plyTypeSize(t[3]) == 0) throw bad("unknown list type in line '" + line + "'");
        e.has_list = true;
        e.list_count_bytes += plyTypeSize(t[2]);
        ++e.lists;
      } else if (t.size() == 3 && plyTypeSize(t[1]) > 0) {
        e.scalar_bytes += plyTypeSize(t[1]);
        ++e.scalars;
      } else {
        throw bad("bad property line " + std::to_string(line_no) + " '" + line + "'");
      }
    } else {
      throw bad("unknown header line " + std::to_string(line_no) + " '" + line.substr(0, 40) + "'");
    }
  }
  if (!ended) throw bad("the header has no end_header (truncated header?)");
  if (format.empty()) throw bad("the header has no format line");
  std::size_t v = elements.size();
  for (std::size_t k = 0; k < elements.size(); ++k)
    if (elements[k].name == "vertex") v = k;
  if (v == elements.size()) throw bad("the header has no 'element vertex'");
  declared_points = elements[v].count;
  // Range scans (Stanford's bun000.ply and kin) carry a range_grid element: PCL's reader then
  // returns the organized grid, num_cols x num_rows points with NaN where no vertex is.
  grid_points = 0;
  for (const PlyElement& e : elements)
    if (e.name == "range_grid") grid_points = e.count;
  const std::streamoff data_offset = in.tellg();
  const std::uint64_t body = data_offset < 0 ? 0 : file_size - static_cast<std::uint64_t>(data_offset);
  // Size checks cover the elements up to the vertices: exact when none of them has list
  // properties, else a lower bound (every list has at least its count; an ascii value takes at
  // least two bytes), which keeps a huge declared count from reaching PCL's reader (it
  // allocates count x point size before reading).
  bool lists = false;
  for (std::size_t k = 0; k <= v; ++k) lists = lists || elements[k].has_list;
  if (lists) {
    std::uint64_t need = 0;
    for (std::size_t k = 0; k <= v; ++k) {
      const PlyElement& e = elements[k];
      const std::uint64_t per = format == "ascii" ? 2 * (e.scalars + e.lists) : e.scalar_bytes + e.list_count_bytes;
      need += e.count * per;
    }
    if (body < need)
      throw IOError(fn + ": " + quoted(path) + " is truncated: the header declares " + std::to_string(declared_points) +
                    " vertices (at least " + std::to_string(need) + " bytes) but the file has " + std::to_string(body) +
                    " bytes of data");
    return;
  }
  if (format == "ascii") {
    for (std::size_t k = 0; k <= v; ++k) {
      const std::uint64_t n = checkAsciiBody(in, elements[k].count, elements[k].scalars, fn, path, elements[k].name);
      if (n < elements[k].count)
        throw IOError(fn + ": " + quoted(path) + " is truncated: the header declares " + std::to_string(elements[k].count) +
                      " " + elements[k].name + " lines but the file has " + std::to_string(n));
    }
  } else {
    std::uint64_t need = 0;
    for (std::size_t k = 0; k <= v; ++k) need += elements[k].count * elements[k].scalar_bytes;
    if (body < need)
      throw IOError(fn + ": " + quoted(path) + " is truncated: the header declares " + std::to_string(declared_points) +
                    " vertices (" + std::to_string(need) + " bytes) but the file has " + std::to_string(body) +
                    " bytes of data");
  }
}

}  // namespace

namespace detail {

void checkPcdFile(const std::string& path, std::uint64_t& declared_points) { checkPcd(path, declared_points); }

void checkPlyFile(const std::string& path, std::uint64_t& declared_points, std::uint64_t& grid_points) {
  checkPly(path, declared_points, grid_points);
}

}  // namespace detail
}  // namespace io
}  // namespace pss

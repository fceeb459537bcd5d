#include <pss/io/cell_complex_io.h>

#include "atomic_file.h"

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace pss {
namespace io {
namespace {

using detail::quoted;

// --- writing ----------------------------------------------------------------------------

template <typename T>
void putBinary(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

void putReal(std::string& out, double v, bool binary, bool dbl) {
  if (binary) {
    if (dbl) putBinary(out, v);
    else putBinary(out, static_cast<float>(v));
  } else {
    char b[32];
    std::snprintf(b, sizeof(b), dbl ? "%.17g" : "%.9g", dbl ? v : double(static_cast<float>(v)));
    out += b;
  }
}

template <typename T>
void putInt(std::string& out, T v, bool binary) {
  if (binary) putBinary(out, v);
  else out += std::to_string(static_cast<long long>(v));
}

// --- reading ----------------------------------------------------------------------------

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool parseType(const std::string& s, Type& t) {
  static const std::map<std::string, Type> names = {
      {"char", Type::Int8},     {"int8", Type::Int8},      {"uchar", Type::UInt8},    {"uint8", Type::UInt8},
      {"short", Type::Int16},   {"int16", Type::Int16},    {"ushort", Type::UInt16},  {"uint16", Type::UInt16},
      {"int", Type::Int32},     {"int32", Type::Int32},    {"uint", Type::UInt32},    {"uint32", Type::UInt32},
      {"float", Type::Float32}, {"float32", Type::Float32}, {"double", Type::Float64}, {"float64", Type::Float64}};
  const auto it = names.find(s);
  if (it == names.end()) return false;
  t = it->second;
  return true;
}

std::size_t typeSize(Type t) {
  switch (t) {
    case Type::Int8:
    case Type::UInt8: return 1;
    case Type::Int16:
    case Type::UInt16: return 2;
    case Type::Int32:
    case Type::UInt32:
    case Type::Float32: return 4;
    case Type::Float64: return 8;
  }
  return 0;
}

struct Property {
  std::string name;
  Type type = Type::Float32;
  bool list = false;
  Type count_type = Type::UInt8;
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> props;
};

/** Reads values in file order from the body, ascii or binary little endian. */
class Body {
public:
  Body(const std::string& data, std::size_t pos, bool binary, const std::string& fn, const std::string& path)
      : data_(data), pos_(pos), binary_(binary), fn_(fn), path_(path) {}

  double read(Type t) {
    if (!binary_) return readAscii(t);
    const std::size_t n = typeSize(t);
    if (pos_ + n > data_.size()) fail("the data ends early (truncated file)");
    const char* p = data_.data() + pos_;
    pos_ += n;
    switch (t) {
      case Type::Int8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
      case Type::UInt8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
      case Type::Int16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
      case Type::UInt16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
      case Type::Int32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
      case Type::UInt32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
      case Type::Float32: { float v; std::memcpy(&v, p, 4); return v; }
      case Type::Float64: { double v; std::memcpy(&v, p, 8); return v; }
    }
    return 0.0;
  }

  void finish() {
    if (binary_) {
      if (pos_ != data_.size()) fail(std::to_string(data_.size() - pos_) + " bytes after the last element");
    } else {
      skipSpace();
      if (pos_ != data_.size()) fail("text after the last element");
    }
  }

  [[noreturn]] void fail(const std::string& why) const { throw IOError(fn_ + ": " + quoted(path_) + ": " + why); }

private:
  void skipSpace() {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
  }
  double readAscii(Type t) {
    skipSpace();
    if (pos_ >= data_.size()) fail("the data ends early (truncated file)");
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    const std::string tok = data_.substr(start, pos_ - start);
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') fail("malformed number '" + tok + "'");
    if (t != Type::Float32 && t != Type::Float64 && v != double(static_cast<long long>(v)))
      fail("'" + tok + "' is not an integer");
    return v;
  }

  const std::string& data_;
  std::size_t pos_;
  bool binary_;
  const std::string& fn_;
  const std::string& path_;
};

}  // namespace

void saveCellComplex(const std::string& path, const CellComplex& complex, const SaveCellComplexOptions& options) {
  complex.validate();
  const bool bin = options.binary, dbl = options.double_precision;
  const char* real = dbl ? "double" : "float";
  std::size_t n_vertices = 0;
  bool tangents = false;
  for (const Cell& c : complex.cells()) {
    n_vertices += c.samples.size();
    for (const CellSample& s : c.samples) tangents = tangents || s.tangent.squaredNorm() > 0.0;
  }
  std::string out;
  out += "ply\n";
  out += bin ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment psc_version 1\n";
  out += "element vertex " + std::to_string(n_vertices) + "\n";
  for (const char* p : {"x", "y", "z", "nx", "ny", "nz"}) out += std::string("property ") + real + " " + p + "\n";
  if (tangents)
    for (const char* p : {"tx", "ty", "tz"}) out += std::string("property ") + real + " " + p + "\n";
  out += "property int cell\n";
  out += "element cell " + std::to_string(complex.size()) + "\n";
  out += "property uchar dim\nproperty uchar closed\n";
  out += std::string("property ") + real + " h\n";
  out += "property list int int boundary\n";
  out += "end_header\n";
  const auto sep = [&](bool last) {
    if (!bin) out += last ? '\n' : ' ';
  };
  for (int id = 0; id < complex.size(); ++id) {
    for (const CellSample& s : complex.cell(id).samples) {
      for (int k = 0; k < 3; ++k) putReal(out, s.position(k), bin, dbl), sep(false);
      for (int k = 0; k < 3; ++k) putReal(out, s.normal(k), bin, dbl), sep(false);
      if (tangents)
        for (int k = 0; k < 3; ++k) putReal(out, s.tangent(k), bin, dbl), sep(false);
      putInt(out, std::int32_t(id), bin);
      sep(true);
    }
  }
  for (int id = 0; id < complex.size(); ++id) {
    const Cell& c = complex.cell(id);
    putInt(out, std::uint8_t(c.dim), bin), sep(false);
    putInt(out, std::uint8_t(c.closed ? 1 : 0), bin), sep(false);
    putReal(out, c.h, bin, dbl), sep(false);
    putInt(out, std::int32_t(c.boundary.size()), bin);
    for (int b : c.boundary) sep(false), putInt(out, std::int32_t(b), bin);
    sep(true);
  }
  detail::writeAtomically("saveCellComplex", path, [&out](const std::string& tmp) -> std::string {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return "cannot open the temporary file";
    f.write(out.data(), std::streamsize(out.size()));
    f.flush();
    return f ? "" : "write failed";
  });
}

CellComplex loadCellComplex(const std::string& path) {
  const std::string fn = "loadCellComplex";
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IOError(fn + ": " + quoted(path) + " cannot be opened (missing or unreadable)");
  const std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto fail = [&](const std::string& why) -> void { throw IOError(fn + ": " + quoted(path) + ": " + why); };

  // Header.
  std::size_t pos = 0;
  const auto nextLine = [&](std::string& line) {
    const std::size_t e = data.find('\n', pos);
    if (e == std::string::npos) return false;
    line = data.substr(pos, e - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = e + 1;
    return true;
  };
  std::string line;
  if (!nextLine(line) || line != "ply") fail("not a PLY file (no 'ply' magic line)");
  bool binary = false, have_format = false, have_version = false, ended = false;
  std::vector<Element> elements;
  while (nextLine(line)) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      std::string fmt, ver;
      ls >> fmt >> ver;
      if (fmt == "ascii") binary = false;
      else if (fmt == "binary_little_endian") binary = true;
      else fail("unsupported format '" + fmt + "' (ascii or binary_little_endian)");
      have_format = true;
    } else if (word == "comment") {
      std::string key, value;
      ls >> key >> value;
      if (key == "psc_version") {
        if (value != "1") fail("psc_version " + value + " is not supported (expected 1)");
        have_version = true;
      }
    } else if (word == "obj_info" || word.empty()) {
      continue;
    } else if (word == "element") {
      Element e;
      if (!(ls >> e.name >> e.count) || e.count < 0) fail("malformed element line '" + line + "'");
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) fail("a property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        p.list = true;
        if (!parseType(ct, p.count_type) || !parseType(it, p.type) || p.name.empty())
          fail("malformed list property '" + line + "'");
      } else {
        ls >> p.name;
        if (!parseType(t, p.type) || p.name.empty()) fail("malformed property '" + line + "'");
      }
      elements.back().props.push_back(p);
    } else if (word == "end_header") {
      ended = true;
      break;
    } else {
      fail("unknown header line '" + line + "'");
    }
  }
  if (!ended) fail("no end_header");
  if (!have_format) fail("no format line");
  if (!have_version) fail("not a cell complex (no 'comment psc_version 1' in the header)");
  const Element* vertex = nullptr;
  const Element* cellel = nullptr;
  for (const Element& e : elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "cell") cellel = &e;
  }
  if (!vertex) fail("no 'vertex' element");
  if (!cellel) fail("no 'cell' element");
  const auto index = [&](const Element& e, const std::string& name, bool required, bool list) {
    for (std::size_t i = 0; i < e.props.size(); ++i)
      if (e.props[i].name == name) {
        if (e.props[i].list != list) fail("property '" + name + "' of '" + e.name + "' must " + (list ? "" : "not ") + "be a list");
        return int(i);
      }
    if (required) fail("element '" + e.name + "' has no property '" + name + "'");
    return -1;
  };
  int vi[10];
  const char* vnames[10] = {"x", "y", "z", "nx", "ny", "nz", "tx", "ty", "tz", "cell"};
  for (int k = 0; k < 10; ++k) vi[k] = index(*vertex, vnames[k], k < 3 || k == 9, false);
  for (const Property& p : vertex->props)
    if (p.list) fail("vertex property '" + p.name + "' is a list");
  const int ci_dim = index(*cellel, "dim", true, false), ci_closed = index(*cellel, "closed", false, false),
            ci_h = index(*cellel, "h", true, false), ci_b = index(*cellel, "boundary", true, true);

  // Body, element by element in header order.
  Body body(data, pos, binary, fn, path);
  std::vector<Cell> cells;
  std::vector<std::pair<int, CellSample>> samples;
  for (const Element& e : elements) {
    for (long long r = 0; r < e.count; ++r) {
      std::vector<double> scal(e.props.size(), 0.0);
      std::vector<int> list;
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (!p.list) {
          scal[k] = body.read(p.type);
          continue;
        }
        const double n = body.read(p.count_type);
        if (n < 0 || n > 1e7) body.fail("list '" + p.name + "' of " + e.name + " " + std::to_string(r) + " has length " + pss::detail::formatNumber(n));
        const bool keep = &e == cellel && int(k) == ci_b;  // other lists are skipped
        for (long long i = 0; i < (long long)n; ++i) {
          const double v = body.read(p.type);
          if (keep) list.push_back(int(v));
        }
      }
      if (&e == vertex) {
        CellSample s;
        for (int k = 0; k < 3; ++k) s.position(k) = scal[std::size_t(vi[k])];
        for (int k = 0; k < 3; ++k) s.normal(k) = vi[3 + k] >= 0 ? scal[std::size_t(vi[3 + k])] : 0.0;
        for (int k = 0; k < 3; ++k) s.tangent(k) = vi[6 + k] >= 0 ? scal[std::size_t(vi[6 + k])] : 0.0;
        samples.push_back({int(scal[std::size_t(vi[9])]), s});
      } else if (&e == cellel) {
        Cell c;
        c.dim = int(scal[std::size_t(ci_dim)]);
        c.closed = ci_closed >= 0 && scal[std::size_t(ci_closed)] != 0.0;
        c.h = scal[std::size_t(ci_h)];
        c.boundary = list;
        cells.push_back(std::move(c));
      }
    }
  }
  body.finish();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const int id = samples[i].first;
    if (id < 0 || id >= int(cells.size()))
      fail("vertex " + std::to_string(i) + " names cell " + std::to_string(id) + ", which does not exist (" +
           std::to_string(cells.size()) + " cells)");
    cells[std::size_t(id)].samples.push_back(samples[i].second);
  }
  CellComplex cc;
  for (Cell& c : cells) cc.addCell(std::move(c));
  cc.validate();
  return cc;
}

}  // namespace io
}  // namespace pss

#include "deform/mesh_file_check.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "deform/obj_file.h"

namespace mvcap {
namespace {

// ---------------- PLY ----------------

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

struct PlyProperty {
  std::string name;
  int bytes = 0;  // scalar size, or the list's item size
  bool is_float = false;
  bool is_signed = false;
  bool is_list = false;
  int count_bytes = 0;  // list count size
  bool count_signed = false;
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
};

// Size and kind of a PLY scalar type name; false for an unknown name.
bool PlyType(const std::string& t, int* bytes, bool* is_float, bool* is_signed) {
  struct Type {
    const char* a;
    const char* b;
    int bytes;
    bool f;
    bool s;
  };
  static const Type kTypes[] = {
      {"char", "int8", 1, false, true},    {"uchar", "uint8", 1, false, false},
      {"short", "int16", 2, false, true},  {"ushort", "uint16", 2, false, false},
      {"int", "int32", 4, false, true},    {"uint", "uint32", 4, false, false},
      {"float", "float32", 4, true, true}, {"double", "float64", 8, true, true}};
  for (const Type& k : kTypes)
    if (t == k.a || t == k.b) {
      *bytes = k.bytes, *is_float = k.f, *is_signed = k.s;
      return true;
    }
  return false;
}

// Reads one binary scalar as a double.
bool ReadBinary(std::istream& in, int bytes, bool is_float, bool is_signed, bool big_endian,
                double* v) {
  unsigned char b[8];
  if (!in.read(reinterpret_cast<char*>(b), bytes)) return false;
  if (big_endian) std::reverse(b, b + bytes);
  if (is_float) {
    if (bytes == 4) {
      float f;
      std::memcpy(&f, b, 4);
      *v = f;
    } else {
      double d;
      std::memcpy(&d, b, 8);
      *v = d;
    }
    return true;
  }
  uint64_t u = 0;
  for (int k = bytes - 1; k >= 0; --k) u = (u << 8) | b[k];
  if (is_signed && bytes < 8 && (u >> (8 * bytes - 1)) != 0) {
    *v = static_cast<double>(static_cast<int64_t>(u) - (int64_t{1} << (8 * bytes)));
  } else {
    *v = static_cast<double>(u);
  }
  return true;
}

class PlyChecker {
 public:
  PlyChecker(std::istream& in, int64_t size_bytes, const std::string& path)
      : in_(in), size_bytes_(size_bytes), path_(path) {}

  bool Run(MeshFileFacts* facts, std::string* error) {
    if (!ReadHeader(error) || !CheckCountsFit(error)) return false;
    for (const PlyElement& e : elements_) {
      if (e.name == "vertex") facts->vertices = e.count;
      if (e.name == "face") facts->faces = e.count;
    }
    vertices_ = facts->vertices;
    for (const PlyElement& e : elements_)
      for (int64_t i = 0; i < e.count; ++i)
        if (!ReadElement(e, i, error)) return false;
    return true;
  }

 private:
  std::string Where() const {
    return format_ == PlyFormat::kAscii ? path_ + ":" + std::to_string(line_) + ": " : path_ + ": ";
  }

  bool Fail(const std::string& what, std::string* error) const {
    *error = Where() + what;
    return false;
  }

  bool ReadHeader(std::string* error) {
    std::string line;
    if (!std::getline(in_, line) || line.rfind("ply", 0) != 0)
      return Fail("not a PLY file (no 'ply' line)", error);
    line_ = 1;
    bool have_format = false;
    while (std::getline(in_, line)) {
      ++line_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      std::istringstream ss(line);
      std::string key;
      ss >> key;
      if (key == "end_header") {
        if (!have_format) return Fail("PLY header without a 'format' line", error);
        return true;
      }
      if (key == "format") {
        // Exactly "format <type> 1.0": OpenMesh 9's PLY reader loops forever printing
        // "Unsupported keyword : format" on a version it cannot parse.
        std::string f, version, extra;
        ss >> f >> version;
        if (version != "1.0" || (ss >> extra))
          return Fail("PLY format line '" + line.substr(0, 80) + "' is not 'format <type> 1.0'",
                      error);
        if (f == "ascii")
          format_ = PlyFormat::kAscii;
        else if (f == "binary_little_endian")
          format_ = PlyFormat::kBinaryLittle;
        else if (f == "binary_big_endian")
          format_ = PlyFormat::kBinaryBig;
        else
          return Fail("unknown PLY format '" + f.substr(0, 40) + "'", error);
        have_format = true;
      } else if (key == "element") {
        PlyElement e;
        std::string count;
        ss >> e.name >> count;
        // Digits only: a count such as "\0\0..." must not pass as 0 (found by fuzz/mesh_ply:
        // OpenMesh then allocates without bound).
        const bool digits = !count.empty() && count.size() <= 12 &&
                            count.find_first_not_of("0123456789") == std::string::npos;
        const double n = digits ? std::strtod(count.c_str(), nullptr) : -1;
        if (!digits || !(n >= 0 && n <= kMaxMeshElements))
          return Fail("element " + e.name.substr(0, 40) + " count '" + count.substr(0, 40) +
                          "' is not in 0.." + std::to_string(kMaxMeshElements),
                      error);
        e.count = static_cast<int64_t>(n);
        elements_.push_back(e);
      } else if (key == "property") {
        if (elements_.empty()) return Fail("PLY property before any element", error);
        PlyProperty p;
        std::string type;
        ss >> type;
        if (type == "list") {
          std::string count_type, item_type;
          ss >> count_type >> item_type >> p.name;
          bool count_float = false;
          if (!PlyType(count_type, &p.count_bytes, &count_float, &p.count_signed) || count_float ||
              !PlyType(item_type, &p.bytes, &p.is_float, &p.is_signed))
            return Fail("bad PLY list property '" + line.substr(0, 80) + "'", error);
          p.is_list = true;
        } else {
          ss >> p.name;
          if (!PlyType(type, &p.bytes, &p.is_float, &p.is_signed))
            return Fail("unknown PLY property type '" + type.substr(0, 40) + "'", error);
        }
        // A name is required: OpenMesh 9's reader takes the next line's first word for it and,
        // when that was end_header, never returns (found by fuzz/mesh_ply).
        if (p.name.empty())
          return Fail("PLY property without a name '" + line.substr(0, 80) + "'", error);
        elements_.back().properties.push_back(p);
      } else if (key != "comment" && key != "obj_info" && !key.empty()) {
        return Fail("unexpected PLY header line '" + line.substr(0, 80) + "'", error);
      }
    }
    return Fail("PLY header without 'end_header'", error);
  }

  // The least number of bytes the declared elements take: a binary scalar its size (a list
  // its count), an ascii value 2 bytes (a digit and a separator).
  bool CheckCountsFit(std::string* error) {
    const std::streamoff at = in_.tellg();
    const double remaining = static_cast<double>(size_bytes_ - (at < 0 ? size_bytes_ : at));
    double needed = 0;
    for (const PlyElement& e : elements_) {
      double per = 0;
      for (const PlyProperty& p : e.properties)
        per += format_ == PlyFormat::kAscii ? 2 : (p.is_list ? p.count_bytes : p.bytes);
      needed += per * static_cast<double>(e.count);
      if (needed > remaining)
        return Fail("the header declares " + std::to_string(e.count) + " " + e.name +
                        " elements, more than the " +
                        std::to_string(static_cast<int64_t>(remaining)) +
                        " bytes after the header can hold (corrupt header or truncated file)",
                    error);
    }
    return true;
  }

  bool ReadValue(const PlyProperty& p, bool count, double* v) {
    if (format_ == PlyFormat::kAscii) {
      std::string token;
      if (!(row_ >> token)) return false;
      char* end = nullptr;
      *v = std::strtod(token.c_str(), &end);
      return !token.empty() && end == token.c_str() + token.size();
    }
    return count ? ReadBinary(in_, p.count_bytes, false, p.count_signed,
                              format_ == PlyFormat::kBinaryBig, v)
                 : ReadBinary(in_, p.bytes, p.is_float, p.is_signed,
                              format_ == PlyFormat::kBinaryBig, v);
  }

  bool ReadElement(const PlyElement& e, int64_t index, std::string* error) {
    if (format_ == PlyFormat::kAscii) {
      std::string line;
      do {
        if (!std::getline(in_, line))
          return Fail("file ends in " + e.name + " " + std::to_string(index) + " of " +
                          std::to_string(e.count) + " (truncated)",
                      error);
        ++line_;
      } while (line.find_first_not_of(" \t\r") == std::string::npos);
      row_.clear();
      row_.str(line);
    }
    const std::string what = e.name + " " + std::to_string(index);
    for (const PlyProperty& p : e.properties) {
      double v = 0;
      if (!p.is_list) {
        if (!ReadValue(p, false, &v))
          return Fail(what + ": file ends or a value is malformed at '" + p.name + "'", error);
        if (e.name == "vertex" && (p.name == "x" || p.name == "y" || p.name == "z") &&
            !CheckCoordinate(what, p.name, v, error))
          return false;
        continue;
      }
      double n = 0;
      if (!ReadValue(p, true, &n) || !(n >= 0 && n <= 1e6) || n != std::floor(n))
        return Fail(what + ": bad list length for '" + p.name + "'", error);
      const bool indices =
          e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index");
      for (int64_t k = 0; k < static_cast<int64_t>(n); ++k) {
        if (!ReadValue(p, false, &v))
          return Fail(what + ": file ends or a value is malformed in '" + p.name + "'", error);
        if (indices && !(v >= 0 && v < static_cast<double>(vertices_)))
          return Fail("face " + std::to_string(index) + " refers to vertex " + Number(v) +
                          " but the file has " + std::to_string(vertices_) + " vertices (0.." +
                          std::to_string(vertices_ - 1) + ")",
                      error);
      }
    }
    return true;
  }

  bool CheckCoordinate(const std::string& what, const std::string& axis, double v,
                       std::string* error) const {
    if (!std::isfinite(v))
      return Fail(what + ": coordinate " + axis + " is not a finite number", error);
    if (std::abs(v) > kMaxMeshCoordinate)
      return Fail(
          what + ": coordinate " + axis + " = " + Number(v) + " is beyond +-1e6 (corrupt file?)",
          error);
    return true;
  }

  static std::string Number(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }

  std::istream& in_;
  int64_t size_bytes_;
  std::string path_;
  PlyFormat format_ = PlyFormat::kAscii;
  std::vector<PlyElement> elements_;
  int64_t vertices_ = 0;
  int line_ = 0;
  std::istringstream row_;
};

}  // namespace

bool CheckMeshStream(std::istream& in, int64_t size_bytes, const std::string& extension,
                     const std::string& path, MeshFileFacts* facts, std::string* error) {
  *facts = MeshFileFacts();
  if (extension == ".ply") return PlyChecker(in, size_bytes, path).Run(facts, error);
  if (extension == ".obj") return ReadObjStream(in, path, nullptr, facts, error);
  return true;
}

bool CheckMeshFile(const std::string& path, MeshFileFacts* facts, std::string* error) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open mesh file";
    return false;
  }
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  return CheckMeshStream(in, ec ? 0 : static_cast<int64_t>(size), ext, path, facts, error);
}

}  // namespace mvcap

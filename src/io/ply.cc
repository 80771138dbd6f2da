#include "vggt_slam/io/ply.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <ostream>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the PLY codec assumes a little-endian host");

namespace {

constexpr size_t kRecordBytes = 3 * sizeof(float) + 3 + sizeof(float);

struct PropertyType {
  const char* names[2];  // PLY 1.0 name and the sized alias
  size_t bytes;
};

constexpr PropertyType kPropertyTypes[] = {
    {{"char", "int8"}, 1},
    {{"uchar", "uint8"}, 1},
    {{"short", "int16"}, 2},
    {{"ushort", "uint16"}, 2},
    {{"int", "int32"}, 4},
    {{"uint", "uint32"}, 4},
    {{"float", "float32"}, 4},
    {{"double", "float64"}, 8},
};

// Index into kPropertyTypes, or -1.
int PropertyTypeIndex(std::string_view name) {
  for (size_t i = 0; i < std::size(kPropertyTypes); ++i) {
    if (name == kPropertyTypes[i].names[0] ||
        name == kPropertyTypes[i].names[1]) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

template <typename T>
double LoadScalar(const char* data) {
  T value;
  std::memcpy(&value, data, sizeof(T));
  return static_cast<double>(value);
}

double DecodeScalar(int type, const char* data) {
  switch (type) {
    case 0:
      return LoadScalar<int8_t>(data);
    case 1:
      return LoadScalar<uint8_t>(data);
    case 2:
      return LoadScalar<int16_t>(data);
    case 3:
      return LoadScalar<uint16_t>(data);
    case 4:
      return LoadScalar<int32_t>(data);
    case 5:
      return LoadScalar<uint32_t>(data);
    case 6:
      return LoadScalar<float>(data);
    default:
      return LoadScalar<double>(data);
  }
}

}  // namespace

std::string PointCloudPlyHeader(size_t num_points) {
  return "ply\n"
         "format binary_little_endian 1.0\n"
         "comment vggt-slam dense points (confidence: network confidence)\n"
         "element vertex " +
         std::to_string(num_points) +
         "\n"
         "property float x\n"
         "property float y\n"
         "property float z\n"
         "property uchar red\n"
         "property uchar green\n"
         "property uchar blue\n"
         "property float confidence\n"
         "end_header\n";
}

void AppendPointCloudPlyRecord(const ColoredPoint& point, std::string* buffer) {
  char record[kRecordBytes];
  std::memcpy(record, point.xyz.data(), 3 * sizeof(float));
  std::memcpy(record + 12, point.rgb.data(), 3);
  std::memcpy(record + 15, &point.confidence, sizeof(float));
  buffer->append(record, kRecordBytes);
}

void WritePointCloudPly(const fs::path& path,
                        const std::vector<ColoredPoint>& points) {
  std::string buffer = PointCloudPlyHeader(points.size());
  buffer.reserve(buffer.size() + points.size() * kRecordBytes);
  for (const ColoredPoint& point : points) {
    AppendPointCloudPlyRecord(point, &buffer);
  }
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      },
      true);
}

const std::vector<double>& PlyVertices::Column(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) {
    VGGT_SLAM_THROW_INPUT("PLY vertices have no property '" << name << "'");
  }
  return columns[it - names.begin()];
}

bool PlyVertices::Has(const std::string& name) const {
  return std::find(names.begin(), names.end(), name) != names.end();
}

PlyVertices ReadPlyVertices(const fs::path& path) {
  RequireFile(path, "PLY file");
  std::ifstream in(path, std::ios::binary);
  if (!in) VGGT_SLAM_THROW_INPUT("cannot open " << path.string());
  const std::string data((std::istreambuf_iterator<char>(in)),
                         std::istreambuf_iterator<char>());
  const std::string where = path.string();

  enum class Format { kUnknown, kBinaryLittleEndian, kAscii };
  Format format = Format::kUnknown;
  PlyVertices vertices;
  std::vector<int> types;
  bool in_vertex = false;
  bool vertex_seen = false;
  size_t offset = 0;
  size_t line_number = 0;
  while (true) {
    const size_t end = data.find('\n', offset);
    if (end == std::string::npos) {
      VGGT_SLAM_THROW_INPUT(where << ": PLY header has no end_header line");
    }
    std::string_view line(data.data() + offset, end - offset);
    offset = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_number == 1) {
      if (line != "ply") VGGT_SLAM_THROW_INPUT(where << ": not a PLY file");
      continue;
    }
    const std::vector<std::string_view> fields = SplitFields(line);
    if (fields.empty() || fields[0] == "comment" || fields[0] == "obj_info") {
      continue;
    }
    if (fields[0] == "end_header") break;
    if (fields[0] == "format" && fields.size() >= 2) {
      if (fields[1] == "binary_little_endian") {
        format = Format::kBinaryLittleEndian;
      } else if (fields[1] == "ascii") {
        format = Format::kAscii;
      } else {
        VGGT_SLAM_THROW_INPUT(where << ": PLY format " << fields[1]
                                    << " is not supported "
                                       "(binary_little_endian or ascii)");
      }
    } else if (fields[0] == "element" && fields.size() == 3) {
      in_vertex = fields[1] == "vertex";
      if (in_vertex) {
        if (vertex_seen) {
          VGGT_SLAM_THROW_INPUT(where << ": two vertex elements");
        }
        vertex_seen = true;
        const std::optional<long long> count = ParseInt(fields[2]);
        if (!count || *count < 0) {
          VGGT_SLAM_THROW_INPUT(where << ":" << line_number
                                      << ": bad vertex count");
        }
        vertices.count = static_cast<size_t>(*count);
      } else if (!vertex_seen) {
        VGGT_SLAM_THROW_INPUT(where << ": element " << fields[1]
                                    << " precedes the vertices");
      }
    } else if (fields[0] == "property" && in_vertex) {
      if (fields.size() != 3 || fields[1] == "list") {
        VGGT_SLAM_THROW_INPUT(where << ":" << line_number
                                    << ": only scalar vertex properties are "
                                       "supported");
      }
      const int type = PropertyTypeIndex(fields[1]);
      if (type < 0) {
        VGGT_SLAM_THROW_INPUT(where << ":" << line_number
                                    << ": unknown property type " << fields[1]);
      }
      types.push_back(type);
      vertices.names.emplace_back(fields[2]);
    }
  }
  if (format == Format::kUnknown || !vertex_seen) {
    VGGT_SLAM_THROW_INPUT(where << ": PLY header lacks format or vertices");
  }
  const size_t num_properties = types.size();
  vertices.columns.assign(num_properties, std::vector<double>());
  if (format == Format::kBinaryLittleEndian) {
    size_t stride = 0;
    for (const int type : types) stride += kPropertyTypes[type].bytes;
    if (stride == 0 || (data.size() - offset) / stride < vertices.count) {
      VGGT_SLAM_THROW_INPUT(where << ": file too short for " << vertices.count
                                  << " vertices");
    }
    for (auto& column : vertices.columns) column.resize(vertices.count);
    const char* record = data.data() + offset;
    for (size_t v = 0; v < vertices.count; ++v) {
      for (size_t p = 0; p < num_properties; ++p) {
        vertices.columns[p][v] = DecodeScalar(types[p], record);
        record += kPropertyTypes[types[p]].bytes;
      }
    }
  } else {
    for (size_t v = 0; v < vertices.count; ++v) {
      const size_t end = data.find('\n', offset);
      const std::string_view line(
          data.data() + offset,
          (end == std::string::npos ? data.size() : end) - offset);
      offset = end == std::string::npos ? data.size() : end + 1;
      const std::vector<std::string_view> fields = SplitFields(line);
      if (fields.size() < num_properties) {
        VGGT_SLAM_THROW_INPUT(where << ": vertex " << v << " has "
                                    << fields.size() << " values, expected "
                                    << num_properties);
      }
      for (size_t p = 0; p < num_properties; ++p) {
        const std::optional<double> value = ParseDouble(fields[p]);
        if (!value) {
          VGGT_SLAM_THROW_INPUT(where << ": vertex " << v
                                      << " has a malformed value");
        }
        vertices.columns[p].push_back(*value);
      }
    }
  }
  return vertices;
}

}  // namespace vggt_slam

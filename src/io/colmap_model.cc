#include "vggt_slam/io/colmap_model.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <ostream>
#include <string_view>
#include <unordered_map>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the COLMAP binary codec assumes a little-endian host");

namespace {

struct CameraModelInfo {
  ColmapCameraModel model;
  const char* name;
  int num_params;
};

constexpr CameraModelInfo kCameraModels[] = {
    {ColmapCameraModel::kSimplePinhole, "SIMPLE_PINHOLE", 3},
    {ColmapCameraModel::kPinhole, "PINHOLE", 4},
    {ColmapCameraModel::kSimpleRadial, "SIMPLE_RADIAL", 4},
    {ColmapCameraModel::kRadial, "RADIAL", 5},
    {ColmapCameraModel::kOpenCv, "OPENCV", 8},
    {ColmapCameraModel::kOpenCvFisheye, "OPENCV_FISHEYE", 8},
    {ColmapCameraModel::kFullOpenCv, "FULL_OPENCV", 12},
    {ColmapCameraModel::kFov, "FOV", 5},
    {ColmapCameraModel::kSimpleRadialFisheye, "SIMPLE_RADIAL_FISHEYE", 4},
    {ColmapCameraModel::kRadialFisheye, "RADIAL_FISHEYE", 5},
    {ColmapCameraModel::kThinPrismFisheye, "THIN_PRISM_FISHEYE", 12},
};

// kCameraModels is indexed by model id.
const CameraModelInfo& InfoOf(ColmapCameraModel model) {
  const int id = static_cast<int>(model);
  VGGT_SLAM_CHECK(id >= 0 && id < static_cast<int>(std::size(kCameraModels)),
                  "unknown camera model " << id);
  return kCameraModels[id];
}

const char* kCamerasName = "cameras";
const char* kImagesName = "images";
const char* kPoints3DName = "points3D";

fs::path ModelFile(const fs::path& folder,
                   const char* stem,
                   ColmapFormat format) {
  return folder / (std::string(stem) +
                   (format == ColmapFormat::kBinary ? ".bin" : ".txt"));
}

bool HasWhitespace(const std::string& text) {
  return std::any_of(text.begin(), text.end(), [](unsigned char c) {
    return std::isspace(c) != 0;
  });
}

// ---------------------------------------------------------------- binary --

class BinaryWriter {
 public:
  template <typename T>
  void Put(T value) {
    static_assert(std::is_arithmetic_v<T>);
    const size_t size = buffer_.size();
    buffer_.resize(size + sizeof(T));
    std::memcpy(buffer_.data() + size, &value, sizeof(T));
  }
  void PutString(const std::string& text) {
    buffer_.append(text);
    buffer_.push_back('\0');
  }
  const std::string& buffer() const { return buffer_; }

 private:
  std::string buffer_;
};

class BinaryReader {
 public:
  BinaryReader(std::string data, fs::path path)
      : data_(std::move(data)), path_(std::move(path)) {}

  template <typename T>
  T Get(const char* what) {
    static_assert(std::is_arithmetic_v<T>);
    Require(sizeof(T), what);
    T value;
    std::memcpy(&value, data_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::string GetString(const char* what) {
    const size_t end = data_.find('\0', offset_);
    if (end == std::string::npos) Truncated(what);
    std::string text = data_.substr(offset_, end - offset_);
    offset_ = end + 1;
    return text;
  }
  // Rejects counts that cannot fit in the rest of the file (a corrupt count
  // must not turn into a huge allocation).
  uint64_t GetCount(size_t min_bytes_per_item, const char* what) {
    const uint64_t count = Get<uint64_t>(what);
    if (min_bytes_per_item > 0 &&
        count > (data_.size() - offset_) / min_bytes_per_item) {
      VGGT_SLAM_THROW_INPUT(path_.string()
                            << ": " << what << " " << count
                            << " exceeds what the file holds (truncated or "
                               "not a COLMAP "
                            << path_.filename().string() << "?)");
    }
    return count;
  }
  bool AtEnd() const { return offset_ == data_.size(); }
  const fs::path& path() const { return path_; }

 private:
  void Require(size_t bytes, const char* what) {
    if (data_.size() - offset_ < bytes) Truncated(what);
  }
  [[noreturn]] void Truncated(const char* what) const {
    VGGT_SLAM_THROW_INPUT(path_.string()
                          << ": file ends inside " << what << " at byte "
                          << offset_ << " (truncated?)");
  }

  std::string data_;
  fs::path path_;
  size_t offset_ = 0;
};

std::string ReadWholeFile(const fs::path& path, const char* what) {
  RequireFile(path, what);
  std::ifstream in(path, std::ios::binary);
  if (!in) VGGT_SLAM_THROW_INPUT("cannot open " << path.string());
  return std::string(std::istreambuf_iterator<char>(in),
                     std::istreambuf_iterator<char>());
}

void WriteBuffer(const fs::path& path, const std::string& buffer, bool binary) {
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      },
      binary);
}

void WriteCamerasBinary(const fs::path& path, const ColmapModel& model) {
  BinaryWriter writer;
  writer.Put<uint64_t>(model.cameras.size());
  for (const auto& [id, camera] : model.cameras) {
    writer.Put<uint32_t>(id);
    writer.Put<int32_t>(static_cast<int32_t>(camera.model));
    writer.Put<uint64_t>(camera.width);
    writer.Put<uint64_t>(camera.height);
    for (const double param : camera.params) writer.Put<double>(param);
  }
  WriteBuffer(path, writer.buffer(), true);
}

void WriteImagesBinary(const fs::path& path, const ColmapModel& model) {
  BinaryWriter writer;
  writer.Put<uint64_t>(model.images.size());
  for (const auto& [id, image] : model.images) {
    writer.Put<uint32_t>(id);
    for (int i = 0; i < 4; ++i)
      writer.Put<double>(image.cam_from_world_qwxyz[i]);
    for (int i = 0; i < 3; ++i) {
      writer.Put<double>(image.cam_from_world_translation[i]);
    }
    writer.Put<uint32_t>(image.camera_id);
    writer.PutString(image.name);
    writer.Put<uint64_t>(image.points2D.size());
    for (const ColmapPoint2D& point : image.points2D) {
      writer.Put<double>(point.xy.x());
      writer.Put<double>(point.xy.y());
      writer.Put<uint64_t>(point.point3D_id);
    }
  }
  WriteBuffer(path, writer.buffer(), true);
}

void WritePoints3DBinary(const fs::path& path, const ColmapModel& model) {
  BinaryWriter writer;
  writer.Put<uint64_t>(model.points3D.size());
  for (const auto& [id, point] : model.points3D) {
    writer.Put<uint64_t>(id);
    for (int i = 0; i < 3; ++i) writer.Put<double>(point.xyz[i]);
    for (int i = 0; i < 3; ++i) writer.Put<uint8_t>(point.rgb[i]);
    writer.Put<double>(point.error);
    writer.Put<uint64_t>(point.track.size());
    for (const ColmapTrackElement& element : point.track) {
      writer.Put<uint32_t>(element.image_id);
      writer.Put<uint32_t>(element.point2D_idx);
    }
  }
  WriteBuffer(path, writer.buffer(), true);
}

void ReadCamerasBinary(const fs::path& path, ColmapModel* model) {
  BinaryReader reader(ReadWholeFile(path, "COLMAP cameras file"), path);
  const uint64_t count = reader.GetCount(24, "the camera count");
  for (uint64_t i = 0; i < count; ++i) {
    ColmapCamera camera;
    camera.camera_id = reader.Get<uint32_t>("a camera id");
    const std::string context =
        path.string() + ": camera " + std::to_string(camera.camera_id);
    camera.model =
        ColmapCameraModelFromId(reader.Get<int32_t>("a camera model"), context);
    camera.width = reader.Get<uint64_t>("a camera width");
    camera.height = reader.Get<uint64_t>("a camera height");
    camera.params.resize(ColmapCameraModelNumParams(camera.model));
    for (double& param : camera.params) {
      param = reader.Get<double>("camera parameters");
    }
    if (!model->cameras.emplace(camera.camera_id, camera).second) {
      VGGT_SLAM_THROW_INPUT(context << " appears twice");
    }
  }
  if (!reader.AtEnd()) {
    VGGT_SLAM_THROW_INPUT(path.string() << ": unexpected bytes after " << count
                                        << " cameras");
  }
}

void ReadImagesBinary(const fs::path& path, ColmapModel* model) {
  BinaryReader reader(ReadWholeFile(path, "COLMAP images file"), path);
  const uint64_t count = reader.GetCount(69, "the image count");
  for (uint64_t i = 0; i < count; ++i) {
    ColmapImage image;
    image.image_id = reader.Get<uint32_t>("an image id");
    for (int k = 0; k < 4; ++k) {
      image.cam_from_world_qwxyz[k] = reader.Get<double>("a quaternion");
    }
    for (int k = 0; k < 3; ++k) {
      image.cam_from_world_translation[k] = reader.Get<double>("a translation");
    }
    image.camera_id = reader.Get<uint32_t>("a camera id");
    image.name = reader.GetString("an image name");
    const uint64_t num_points = reader.GetCount(24, "the 2-D point count");
    image.points2D.resize(num_points);
    for (ColmapPoint2D& point : image.points2D) {
      point.xy.x() = reader.Get<double>("a 2-D point");
      point.xy.y() = reader.Get<double>("a 2-D point");
      point.point3D_id = reader.Get<uint64_t>("a 3-D point id");
    }
    const uint32_t id = image.image_id;
    if (!model->images.emplace(id, std::move(image)).second) {
      VGGT_SLAM_THROW_INPUT(path.string()
                            << ": image " << id << " appears twice");
    }
  }
  if (!reader.AtEnd()) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": unexpected bytes after " << count << " images");
  }
}

void ReadPoints3DBinary(const fs::path& path, ColmapModel* model) {
  BinaryReader reader(ReadWholeFile(path, "COLMAP points3D file"), path);
  const uint64_t count = reader.GetCount(43, "the point count");
  for (uint64_t i = 0; i < count; ++i) {
    ColmapPoint3D point;
    point.point3D_id = reader.Get<uint64_t>("a point id");
    for (int k = 0; k < 3; ++k) point.xyz[k] = reader.Get<double>("a point");
    for (int k = 0; k < 3; ++k) point.rgb[k] = reader.Get<uint8_t>("a colour");
    point.error = reader.Get<double>("a point error");
    const uint64_t length = reader.GetCount(8, "a track length");
    point.track.resize(length);
    for (ColmapTrackElement& element : point.track) {
      element.image_id = reader.Get<uint32_t>("a track");
      element.point2D_idx = reader.Get<uint32_t>("a track");
    }
    const uint64_t id = point.point3D_id;
    if (!model->points3D.emplace(id, std::move(point)).second) {
      VGGT_SLAM_THROW_INPUT(path.string()
                            << ": point " << id << " appears twice");
    }
  }
  if (!reader.AtEnd()) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": unexpected bytes after " << count << " points");
  }
}

// ------------------------------------------------------------------ text --

// Shortest representation that reads back to the same double.
void AppendDouble(double value, std::string* out) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

template <typename T>
void AppendInt(T value, std::string* out) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

void WriteCamerasText(const fs::path& path, const ColmapModel& model) {
  std::string text =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      "# Number of cameras: " +
      std::to_string(model.cameras.size()) + "\n";
  for (const auto& [id, camera] : model.cameras) {
    AppendInt(id, &text);
    text += ' ';
    text += ColmapCameraModelName(camera.model);
    text += ' ';
    AppendInt(camera.width, &text);
    text += ' ';
    AppendInt(camera.height, &text);
    for (const double param : camera.params) {
      text += ' ';
      AppendDouble(param, &text);
    }
    text += '\n';
  }
  WriteBuffer(path, text, false);
}

void WriteImagesText(const fs::path& path, const ColmapModel& model) {
  size_t num_observations = 0;
  for (const auto& [id, image] : model.images) {
    for (const ColmapPoint2D& point : image.points2D) {
      num_observations += point.point3D_id != kColmapInvalidPoint3DId;
    }
  }
  const double mean_observations =
      model.images.empty() ? 0.0
                           : static_cast<double>(num_observations) /
                                 static_cast<double>(model.images.size());
  std::string text =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      "# Number of images: " +
      std::to_string(model.images.size()) + ", mean observations per image: ";
  AppendDouble(mean_observations, &text);
  text += '\n';
  for (const auto& [id, image] : model.images) {
    AppendInt(id, &text);
    for (int i = 0; i < 4; ++i) {
      text += ' ';
      AppendDouble(image.cam_from_world_qwxyz[i], &text);
    }
    for (int i = 0; i < 3; ++i) {
      text += ' ';
      AppendDouble(image.cam_from_world_translation[i], &text);
    }
    text += ' ';
    AppendInt(image.camera_id, &text);
    text += ' ';
    text += image.name;
    text += '\n';
    // The second line is mandatory, even when empty: readers pair lines.
    bool first = true;
    for (const ColmapPoint2D& point : image.points2D) {
      if (!first) text += ' ';
      first = false;
      AppendDouble(point.xy.x(), &text);
      text += ' ';
      AppendDouble(point.xy.y(), &text);
      text += ' ';
      if (point.point3D_id == kColmapInvalidPoint3DId) {
        text += "-1";
      } else {
        AppendInt(point.point3D_id, &text);
      }
    }
    text += '\n';
  }
  WriteBuffer(path, text, false);
}

void WritePoints3DText(const fs::path& path, const ColmapModel& model) {
  std::string text =
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, "
      "POINT2D_IDX)\n"
      "# Number of points: " +
      std::to_string(model.points3D.size()) + ", mean track length: ";
  AppendDouble(model.MeanTrackLength(), &text);
  text += '\n';
  for (const auto& [id, point] : model.points3D) {
    AppendInt(id, &text);
    for (int i = 0; i < 3; ++i) {
      text += ' ';
      AppendDouble(point.xyz[i], &text);
    }
    for (int i = 0; i < 3; ++i) {
      text += ' ';
      AppendInt(static_cast<int>(point.rgb[i]), &text);
    }
    text += ' ';
    AppendDouble(point.error, &text);
    for (const ColmapTrackElement& element : point.track) {
      text += ' ';
      AppendInt(element.image_id, &text);
      text += ' ';
      AppendInt(element.point2D_idx, &text);
    }
    text += '\n';
  }
  WriteBuffer(path, text, false);
}

// Fields of one text line, split on spaces and tabs only (names may contain
// commas).
std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > begin) tokens.push_back(line.substr(begin, i - begin));
  }
  return tokens;
}

class TextLine {
 public:
  TextLine(const fs::path& path, size_t line_number)
      : path_(path), line_number_(line_number) {}

  [[noreturn]] void Fail(const std::string& message) const {
    VGGT_SLAM_THROW_INPUT(path_.string()
                          << ":" << line_number_ << ": " << message);
  }
  double Double(std::string_view token, const char* what) const {
    const std::optional<double> value = ParseDouble(token);
    if (!value) {
      Fail(std::string("expected a number for ") + what + ", got '" +
           std::string(token) + "'");
    }
    return *value;
  }
  template <typename T>
  T Unsigned(std::string_view token, const char* what) const {
    T value = 0;
    const auto [end, error] =
        std::from_chars(token.data(), token.data() + token.size(), value);
    if (error != std::errc() || end != token.data() + token.size()) {
      Fail(std::string("expected a non-negative integer for ") + what +
           ", got '" + std::string(token) + "'");
    }
    return value;
  }

 private:
  const fs::path& path_;
  size_t line_number_;
};

bool IsDataLine(const std::string& line) {
  const std::string_view trimmed = Trim(line);
  return !trimmed.empty() && trimmed.front() != '#';
}

void ReadCamerasText(const fs::path& path, ColmapModel* model) {
  const std::vector<std::string> lines = ReadLines(path);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!IsDataLine(lines[i])) continue;
    const TextLine line(path, i + 1);
    const std::vector<std::string_view> tokens = Tokens(lines[i]);
    if (tokens.size() < 4) {
      line.Fail("expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    }
    ColmapCamera camera;
    camera.camera_id = line.Unsigned<uint32_t>(tokens[0], "CAMERA_ID");
    camera.model = ColmapCameraModelFromName(
        std::string(tokens[1]), path.string() + ":" + std::to_string(i + 1));
    camera.width = line.Unsigned<uint64_t>(tokens[2], "WIDTH");
    camera.height = line.Unsigned<uint64_t>(tokens[3], "HEIGHT");
    const size_t expected = ColmapCameraModelNumParams(camera.model);
    if (tokens.size() != 4 + expected) {
      line.Fail(std::string(ColmapCameraModelName(camera.model)) + " needs " +
                std::to_string(expected) + " parameters, got " +
                std::to_string(tokens.size() - 4));
    }
    for (size_t k = 4; k < tokens.size(); ++k) {
      camera.params.push_back(line.Double(tokens[k], "PARAMS"));
    }
    if (!model->cameras.emplace(camera.camera_id, camera).second) {
      line.Fail("camera " + std::to_string(camera.camera_id) +
                " appears twice");
    }
  }
}

void ReadImagesText(const fs::path& path, ColmapModel* model) {
  const std::vector<std::string> lines = ReadLines(path);
  size_t i = 0;
  while (i < lines.size()) {
    if (!IsDataLine(lines[i])) {
      ++i;
      continue;
    }
    const TextLine line(path, i + 1);
    const std::vector<std::string_view> tokens = Tokens(lines[i]);
    if (tokens.size() != 10) {
      line.Fail(
          "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME (10 fields, "
          "no spaces in NAME), got " +
          std::to_string(tokens.size()) + " fields");
    }
    ColmapImage image;
    image.image_id = line.Unsigned<uint32_t>(tokens[0], "IMAGE_ID");
    for (int k = 0; k < 4; ++k) {
      image.cam_from_world_qwxyz[k] = line.Double(tokens[1 + k], "QVEC");
    }
    for (int k = 0; k < 3; ++k) {
      image.cam_from_world_translation[k] = line.Double(tokens[5 + k], "TVEC");
    }
    image.camera_id = line.Unsigned<uint32_t>(tokens[8], "CAMERA_ID");
    image.name = std::string(tokens[9]);
    // The points line follows directly; it may be empty but must exist.
    if (i + 1 >= lines.size()) {
      line.Fail("image " + std::to_string(image.image_id) +
                " lacks its second line (POINTS2D[], possibly empty)");
    }
    const TextLine points_line(path, i + 2);
    const std::vector<std::string_view> values = Tokens(lines[i + 1]);
    if (values.size() % 3 != 0) {
      points_line.Fail("POINTS2D[] needs triples X Y POINT3D_ID, got " +
                       std::to_string(values.size()) + " values");
    }
    image.points2D.resize(values.size() / 3);
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      ColmapPoint2D& point = image.points2D[k];
      point.xy.x() = points_line.Double(values[3 * k], "X");
      point.xy.y() = points_line.Double(values[3 * k + 1], "Y");
      const std::string_view id = values[3 * k + 2];
      point.point3D_id = id == "-1"
                             ? kColmapInvalidPoint3DId
                             : points_line.Unsigned<uint64_t>(id, "POINT3D_ID");
    }
    const uint32_t id = image.image_id;
    if (!model->images.emplace(id, std::move(image)).second) {
      line.Fail("image " + std::to_string(id) + " appears twice");
    }
    i += 2;
  }
}

void ReadPoints3DText(const fs::path& path, ColmapModel* model) {
  const std::vector<std::string> lines = ReadLines(path);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!IsDataLine(lines[i])) continue;
    const TextLine line(path, i + 1);
    const std::vector<std::string_view> tokens = Tokens(lines[i]);
    if (tokens.size() < 8 || (tokens.size() - 8) % 2 != 0) {
      line.Fail(
          "expected POINT3D_ID X Y Z R G B ERROR followed by (IMAGE_ID, "
          "POINT2D_IDX) pairs");
    }
    ColmapPoint3D point;
    point.point3D_id = line.Unsigned<uint64_t>(tokens[0], "POINT3D_ID");
    for (int k = 0; k < 3; ++k)
      point.xyz[k] = line.Double(tokens[1 + k], "XYZ");
    for (int k = 0; k < 3; ++k) {
      const uint32_t value = line.Unsigned<uint32_t>(tokens[4 + k], "RGB");
      if (value > 255) line.Fail("colour values must be 0..255");
      point.rgb[k] = static_cast<uint8_t>(value);
    }
    point.error = line.Double(tokens[7], "ERROR");
    for (size_t k = 8; k < tokens.size(); k += 2) {
      point.track.push_back(
          {line.Unsigned<uint32_t>(tokens[k], "IMAGE_ID"),
           line.Unsigned<uint32_t>(tokens[k + 1], "POINT2D_IDX")});
    }
    const uint64_t id = point.point3D_id;
    if (!model->points3D.emplace(id, std::move(point)).second) {
      line.Fail("point " + std::to_string(id) + " appears twice");
    }
  }
}

}  // namespace

const char* ColmapCameraModelName(ColmapCameraModel model) {
  return InfoOf(model).name;
}

int ColmapCameraModelNumParams(ColmapCameraModel model) {
  return InfoOf(model).num_params;
}

ColmapCameraModel ColmapCameraModelFromName(const std::string& name,
                                            const std::string& context) {
  for (const CameraModelInfo& info : kCameraModels) {
    if (name == info.name) return info.model;
  }
  VGGT_SLAM_THROW_INPUT(context << ": unknown camera model '" << name
                                << "' (COLMAP 3.8 names such as PINHOLE, "
                                   "SIMPLE_RADIAL, OPENCV)");
}

ColmapCameraModel ColmapCameraModelFromId(int id, const std::string& context) {
  for (const CameraModelInfo& info : kCameraModels) {
    if (id == static_cast<int>(info.model)) return info.model;
  }
  VGGT_SLAM_THROW_INPUT(context << ": unknown camera model id " << id
                                << " (COLMAP 3.8 ids are 0..10)");
}

Rigid3d ColmapImage::CamFromWorld() const {
  const Eigen::Quaterniond rotation(cam_from_world_qwxyz[0],
                                    cam_from_world_qwxyz[1],
                                    cam_from_world_qwxyz[2],
                                    cam_from_world_qwxyz[3]);
  Rigid3d cam_from_world = Rigid3d::Identity();
  cam_from_world.linear() = rotation.normalized().toRotationMatrix();
  cam_from_world.translation() = cam_from_world_translation;
  return cam_from_world;
}

void ColmapImage::SetCamFromWorld(const Rigid3d& cam_from_world) {
  Eigen::Quaterniond rotation(cam_from_world.linear());
  rotation.normalize();
  if (rotation.w() < 0) rotation.coeffs() = -rotation.coeffs();
  cam_from_world_qwxyz = {
      rotation.w(), rotation.x(), rotation.y(), rotation.z()};
  cam_from_world_translation = cam_from_world.translation();
}

size_t ColmapModel::NumObservations() const {
  size_t count = 0;
  for (const auto& [id, point] : points3D) count += point.track.size();
  return count;
}

double ColmapModel::MeanTrackLength() const {
  if (points3D.empty()) return 0.0;
  return static_cast<double>(NumObservations()) /
         static_cast<double>(points3D.size());
}

void ColmapModel::Validate() const {
  for (const auto& [id, camera] : cameras) {
    if (camera.camera_id != id) {
      VGGT_SLAM_THROW_INPUT("camera " << id << " is stored under id "
                                      << camera.camera_id);
    }
    const size_t expected = ColmapCameraModelNumParams(camera.model);
    if (camera.params.size() != expected) {
      VGGT_SLAM_THROW_INPUT("camera "
                            << id << ": " << ColmapCameraModelName(camera.model)
                            << " needs " << expected << " parameters, has "
                            << camera.params.size());
    }
    if (camera.width == 0 || camera.height == 0) {
      VGGT_SLAM_THROW_INPUT("camera " << id << " has a zero image size");
    }
    for (const double param : camera.params) {
      if (!std::isfinite(param)) {
        VGGT_SLAM_THROW_INPUT("camera " << id << " has a non-finite parameter");
      }
    }
  }
  std::unordered_map<std::string, uint32_t> names;
  // Number of 2-D points that name each 3-D point.
  std::unordered_map<uint64_t, size_t> references;
  for (const auto& [id, image] : images) {
    if (image.image_id != id) {
      VGGT_SLAM_THROW_INPUT("image " << id << " is stored under id "
                                     << image.image_id);
    }
    if (image.name.empty() || HasWhitespace(image.name)) {
      VGGT_SLAM_THROW_INPUT("image " << id << " name '" << image.name
                                     << "' is empty or contains whitespace, "
                                        "which COLMAP's images.txt cannot "
                                        "hold; rename the file");
    }
    if (const auto [it, inserted] = names.emplace(image.name, id); !inserted) {
      VGGT_SLAM_THROW_INPUT("images " << it->second << " and " << id
                                      << " share the name " << image.name);
    }
    if (cameras.count(image.camera_id) == 0) {
      VGGT_SLAM_THROW_INPUT("image " << id << " (" << image.name
                                     << ") uses missing camera "
                                     << image.camera_id);
    }
    const double norm = image.cam_from_world_qwxyz.norm();
    if (!image.cam_from_world_qwxyz.allFinite() ||
        !image.cam_from_world_translation.allFinite() || !(norm > 0.5) ||
        !(norm < 1.5)) {
      VGGT_SLAM_THROW_INPUT("image " << id << " (" << image.name
                                     << ") has a non-finite pose or a "
                                        "quaternion far from unit length");
    }
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      const ColmapPoint2D& point = image.points2D[k];
      if (!point.xy.allFinite()) {
        VGGT_SLAM_THROW_INPUT("image " << id << " (" << image.name
                                       << "): 2-D point " << k
                                       << " is not finite");
      }
      if (point.point3D_id == kColmapInvalidPoint3DId) continue;
      if (points3D.count(point.point3D_id) == 0) {
        VGGT_SLAM_THROW_INPUT(
            "image " << id << " (" << image.name << "): 2-D point " << k
                     << " names missing 3-D point " << point.point3D_id);
      }
      ++references[point.point3D_id];
    }
  }
  for (const auto& [id, point] : points3D) {
    if (point.point3D_id != id) {
      VGGT_SLAM_THROW_INPUT("point " << id << " is stored under id "
                                     << point.point3D_id);
    }
    if (id == kColmapInvalidPoint3DId) {
      VGGT_SLAM_THROW_INPUT("point id " << id << " is reserved for 'none'");
    }
    if (!point.xyz.allFinite() || std::isnan(point.error)) {
      VGGT_SLAM_THROW_INPUT("point " << id << " is not finite");
    }
    std::vector<std::pair<uint32_t, uint32_t>> elements;
    elements.reserve(point.track.size());
    for (const ColmapTrackElement& element : point.track) {
      const auto image = images.find(element.image_id);
      if (image == images.end() ||
          element.point2D_idx >= image->second.points2D.size()) {
        VGGT_SLAM_THROW_INPUT("point " << id << ": track names image "
                                       << element.image_id << " 2-D point "
                                       << element.point2D_idx
                                       << ", which does not exist");
      }
      if (image->second.points2D[element.point2D_idx].point3D_id != id) {
        VGGT_SLAM_THROW_INPUT("point " << id << ": image " << element.image_id
                                       << " 2-D point " << element.point2D_idx
                                       << " does not refer back to it");
      }
      elements.emplace_back(element.image_id, element.point2D_idx);
    }
    std::sort(elements.begin(), elements.end());
    if (std::adjacent_find(elements.begin(), elements.end()) !=
        elements.end()) {
      VGGT_SLAM_THROW_INPUT("point " << id
                                     << ": a track lists the same 2-D point "
                                        "twice");
    }
    const auto referenced = references.find(id);
    const size_t count =
        referenced == references.end() ? 0 : referenced->second;
    if (count != point.track.size()) {
      VGGT_SLAM_THROW_INPUT("point " << id << " has a track of "
                                     << point.track.size() << " but " << count
                                     << " 2-D points refer to it");
    }
  }
}

ColmapFormat ParseColmapFormat(const std::string& name) {
  const std::string lower = ToLower(name);
  if (lower == "bin") return ColmapFormat::kBinary;
  if (lower == "txt") return ColmapFormat::kText;
  VGGT_SLAM_THROW_INPUT("unknown COLMAP output type '" << name
                                                       << "' (BIN or TXT)");
}

const char* ColmapFormatName(ColmapFormat format) {
  return format == ColmapFormat::kBinary ? "BIN" : "TXT";
}

void WriteColmapModel(const fs::path& folder,
                      const ColmapModel& model,
                      ColmapFormat format) {
  model.Validate();
  if (format == ColmapFormat::kBinary) {
    WriteCamerasBinary(ModelFile(folder, kCamerasName, format), model);
    WriteImagesBinary(ModelFile(folder, kImagesName, format), model);
    WritePoints3DBinary(ModelFile(folder, kPoints3DName, format), model);
  } else {
    WriteCamerasText(ModelFile(folder, kCamerasName, format), model);
    WriteImagesText(ModelFile(folder, kImagesName, format), model);
    WritePoints3DText(ModelFile(folder, kPoints3DName, format), model);
  }
}

ColmapModel ReadColmapModel(const fs::path& folder, ColmapFormat format) {
  ColmapModel model;
  if (format == ColmapFormat::kBinary) {
    ReadCamerasBinary(ModelFile(folder, kCamerasName, format), &model);
    ReadImagesBinary(ModelFile(folder, kImagesName, format), &model);
    ReadPoints3DBinary(ModelFile(folder, kPoints3DName, format), &model);
  } else {
    ReadCamerasText(ModelFile(folder, kCamerasName, format), &model);
    ReadImagesText(ModelFile(folder, kImagesName, format), &model);
    ReadPoints3DText(ModelFile(folder, kPoints3DName, format), &model);
  }
  try {
    model.Validate();
  } catch (const InputError& error) {
    VGGT_SLAM_THROW_INPUT("COLMAP model in " << folder.string() << ": "
                                             << error.what());
  }
  return model;
}

ColmapModel ReadColmapModel(const fs::path& folder) {
  std::error_code error;
  const bool binary =
      fs::exists(ModelFile(folder, kCamerasName, ColmapFormat::kBinary), error);
  return ReadColmapModel(folder,
                         binary ? ColmapFormat::kBinary : ColmapFormat::kText);
}

}  // namespace vggt_slam

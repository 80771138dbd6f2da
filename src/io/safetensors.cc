#include "vggt_slam/io/safetensors.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <set>
#include <tuple>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {

using Json = nlohmann::json;

// The reference implementation refuses headers above 100 MB; a larger one
// can only be an attack on memory.
constexpr uint64_t kMaxHeaderBytes = 100'000'000;
// Root object (0) -> tensor entry (1) -> shape/data_offsets array (2).
constexpr int kMaxJsonDepth = 2;
constexpr char kMetadataKey[] = "__metadata__";

// A non-negative JSON integer, or nullopt for anything else (negative,
// fractional, boolean, string, or beyond uint64).
std::optional<uint64_t> AsUnsigned(const Json& value) {
  if (value.is_number_unsigned()) return value.get<uint64_t>();
  if (value.is_number_integer() && value.get<int64_t>() >= 0) {
    return static_cast<uint64_t>(value.get<int64_t>());
  }
  return std::nullopt;
}

// Rejects duplicate keys at any level (nlohmann keeps the last one silently,
// which would let two readers disagree on a file) and nesting deeper than
// the format uses (so that a deeply nested header cannot exhaust the stack).
class HeaderGuard {
 public:
  explicit HeaderGuard(const std::string& label) : label_(label) {}

  bool operator()(int depth, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        CheckDepth(depth);
        keys_.emplace_back();
        break;
      case Json::parse_event_t::array_start:
        CheckDepth(depth);
        break;
      case Json::parse_event_t::object_end:
        if (!keys_.empty()) keys_.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!keys_.empty() &&
            !keys_.back().insert(parsed.get<std::string>()).second) {
          VGGT_SLAM_THROW_INPUT(label_ << ": safetensors header has the key '"
                                       << parsed.get<std::string>()
                                       << "' twice; names must be unique");
        }
        break;
      default:
        break;
    }
    return true;
  }

 private:
  void CheckDepth(int depth) const {
    if (depth > kMaxJsonDepth) {
      VGGT_SLAM_THROW_INPUT(label_
                            << ": safetensors header nests deeper than the "
                               "format allows ({name: {shape: [...]}})");
    }
  }

  const std::string& label_;
  std::vector<std::set<std::string>> keys_;
};

struct Entry {
  std::string name;
  uint64_t begin = 0;
  uint64_t end = 0;
};

}  // namespace

std::shared_ptr<const SafetensorsFile> SafetensorsFile::Open(
    const std::filesystem::path& path) {
  RequireFile(path, "safetensors file");
  std::shared_ptr<SafetensorsFile> file(new SafetensorsFile());
  file->path_ = path;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    VGGT_SLAM_THROW_INPUT("cannot open " << path.string() << ": "
                                         << std::strerror(errno));
  }
  struct stat info {};
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    ::close(fd);
    VGGT_SLAM_THROW_INPUT(path.string() << " is not a readable regular file");
  }
  const size_t size = static_cast<size_t>(info.st_size);
  // mmap refuses length 0; an empty file gets the "too small" error below.
  if (size > 0) {
    void* mapped = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    const int map_errno = errno;
    ::close(fd);
    if (mapped == MAP_FAILED) {
      VGGT_SLAM_THROW_INPUT("cannot map " << path.string() << ": "
                                          << std::strerror(map_errno));
    }
    file->mapped_ = static_cast<const std::byte*>(mapped);
    file->mapped_size_ = size;
    file->is_mapped_ = true;
  } else {
    ::close(fd);
  }
  file->Parse(path.string());
  return file;
}

std::shared_ptr<const SafetensorsFile> SafetensorsFile::FromBuffer(
    const std::string& bytes, const std::string& label) {
  std::shared_ptr<SafetensorsFile> file(new SafetensorsFile());
  file->path_ = label;
  file->buffer_.resize(bytes.size());
  // memcpy with an empty vector's null data() is undefined even for 0 bytes.
  if (!bytes.empty()) {
    std::memcpy(file->buffer_.data(), bytes.data(), bytes.size());
  }
  file->mapped_ = file->buffer_.data();
  file->mapped_size_ = file->buffer_.size();
  file->Parse(label);
  return file;
}

SafetensorsFile::~SafetensorsFile() {
  if (is_mapped_) {
    ::munmap(const_cast<std::byte*>(mapped_), mapped_size_);
  }
}

void SafetensorsFile::Parse(const std::string& label) {
  if (mapped_size_ < 8) {
    VGGT_SLAM_THROW_INPUT(label << " is too small for a safetensors file ("
                                << mapped_size_
                                << " bytes; the header length alone is 8)");
  }
  uint64_t header_bytes = 0;
  for (int i = 7; i >= 0; --i) {
    header_bytes = (header_bytes << 8) | std::to_integer<uint64_t>(mapped_[i]);
  }
  if (header_bytes > kMaxHeaderBytes) {
    VGGT_SLAM_THROW_INPUT(label << ": safetensors header length "
                                << header_bytes << " exceeds the limit of "
                                << kMaxHeaderBytes << " bytes");
  }
  if (header_bytes > mapped_size_ - 8) {
    VGGT_SLAM_THROW_INPUT(label << ": safetensors header length "
                                << header_bytes << " runs past the end of the "
                                << mapped_size_ << "-byte file (truncated?)");
  }
  const char* header = reinterpret_cast<const char*>(mapped_ + 8);
  if (header_bytes == 0 || header[0] != '{') {
    VGGT_SLAM_THROW_INPUT(label << ": safetensors header does not start with "
                                   "'{' (not a safetensors file?)");
  }
  const uint64_t data_begin = 8 + header_bytes;
  const uint64_t data_size = mapped_size_ - data_begin;

  Json root;
  try {
    root = Json::parse(header, header + header_bytes, HeaderGuard(label));
  } catch (const Json::exception& error) {
    VGGT_SLAM_THROW_INPUT(label << ": safetensors header is not valid UTF-8 "
                                   "JSON: "
                                << error.what());
  }
  if (!root.is_object()) {
    VGGT_SLAM_THROW_INPUT(label << ": safetensors header is not a JSON object");
  }

  std::vector<Entry> entries;
  for (const auto& [name, value] : root.items()) {
    if (name == kMetadataKey) {
      if (!value.is_object()) {
        VGGT_SLAM_THROW_INPUT(label << ": " << kMetadataKey
                                    << " must be an object of strings");
      }
      for (const auto& [key, text] : value.items()) {
        if (!text.is_string()) {
          VGGT_SLAM_THROW_INPUT(label << ": " << kMetadataKey << " entry '"
                                      << key << "' is not a string");
        }
        metadata_[key] = text.get<std::string>();
      }
      continue;
    }
    const std::string where = label + ": tensor '" + name + "'";
    if (!value.is_object()) {
      VGGT_SLAM_THROW_INPUT(where << " is not an object with dtype, shape and "
                                     "data_offsets");
    }
    for (const auto& [field, ignored] : value.items()) {
      if (field != "dtype" && field != "shape" && field != "data_offsets") {
        VGGT_SLAM_THROW_INPUT(where << " has unknown field '" << field
                                    << "' (valid: dtype, shape, data_offsets)");
      }
    }
    const auto dtype_it = value.find("dtype");
    if (dtype_it == value.end() || !dtype_it->is_string()) {
      VGGT_SLAM_THROW_INPUT(where << " has no string field 'dtype'");
    }
    DType dtype;
    try {
      dtype = ParseDType(dtype_it->get<std::string>());
    } catch (const InputError& error) {
      VGGT_SLAM_THROW_INPUT(where << " has " << error.what());
    }
    const auto shape_it = value.find("shape");
    if (shape_it == value.end() || !shape_it->is_array()) {
      VGGT_SLAM_THROW_INPUT(where << " has no array field 'shape'");
    }
    TensorView view;
    view.dtype = dtype;
    uint64_t num_bytes = DTypeSize(dtype);
    for (const Json& dim_json : *shape_it) {
      const std::optional<uint64_t> dim = AsUnsigned(dim_json);
      if (!dim ||
          *dim > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
        VGGT_SLAM_THROW_INPUT(where << " has shape entry " << dim_json.dump()
                                    << "; dimensions must be non-negative "
                                       "integers");
      }
      if (__builtin_mul_overflow(num_bytes, *dim, &num_bytes)) {
        VGGT_SLAM_THROW_INPUT(where << ": shape " << shape_it->dump()
                                    << " overflows 64-bit byte counts");
      }
      view.shape.push_back(static_cast<int64_t>(*dim));
    }
    const auto offsets_it = value.find("data_offsets");
    if (offsets_it == value.end() || !offsets_it->is_array() ||
        offsets_it->size() != 2) {
      VGGT_SLAM_THROW_INPUT(where << " has no field 'data_offsets' of the form "
                                     "[begin, end]");
    }
    const std::optional<uint64_t> begin = AsUnsigned((*offsets_it)[0]);
    const std::optional<uint64_t> end = AsUnsigned((*offsets_it)[1]);
    if (!begin || !end) {
      VGGT_SLAM_THROW_INPUT(where << " has data_offsets " << offsets_it->dump()
                                  << "; both must be non-negative integers");
    }
    if (*begin > *end) {
      VGGT_SLAM_THROW_INPUT(where << " has data_offsets [" << *begin << ", "
                                  << *end << "] with begin > end");
    }
    if (*end > data_size) {
      VGGT_SLAM_THROW_INPUT(where << " has data_offsets [" << *begin << ", "
                                  << *end << "] beyond the " << data_size
                                  << "-byte data block");
    }
    if (*end - *begin != num_bytes) {
      VGGT_SLAM_THROW_INPUT(
          where << ": data_offsets [" << *begin << ", " << *end << "] hold "
                << (*end - *begin) << " bytes but " << DTypeName(dtype)
                << " shape " << shape_it->dump() << " needs " << num_bytes);
    }
    view.data = mapped_ + data_begin + *begin;
    view.num_bytes = static_cast<size_t>(num_bytes);
    tensors_.emplace(name, std::move(view));
    entries.push_back({name, *begin, *end});
  }

  // The tensors must tile the data block: an overlap would alias two
  // tensors, a gap or tail would hide bytes (polyglot files).
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return std::tie(a.begin, a.end, a.name) < std::tie(b.begin, b.end, b.name);
  });
  uint64_t covered = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    const Entry& entry = entries[i];
    if (entry.begin < covered) {
      VGGT_SLAM_THROW_INPUT(label << ": tensor '" << entry.name
                                  << "' overlaps tensor '"
                                  << entries[i - 1].name << "' (bytes "
                                  << entry.begin << ".." << covered << ")");
    }
    if (entry.begin > covered) {
      VGGT_SLAM_THROW_INPUT(label << ": gap of " << (entry.begin - covered)
                                  << " unused bytes before tensor '"
                                  << entry.name << "' at offset " << covered);
    }
    covered = entry.end;
    names_.push_back(entry.name);
  }
  if (covered != data_size) {
    VGGT_SLAM_THROW_INPUT(label << ": " << (data_size - covered)
                                << " bytes after the last tensor are not "
                                   "covered by any tensor (the data block "
                                   "must be exactly the tensors)");
  }
}

bool SafetensorsFile::Contains(const std::string& name) const {
  return tensors_.count(name) > 0;
}

const TensorView& SafetensorsFile::Get(const std::string& name) const {
  const auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    VGGT_SLAM_THROW_INPUT(path_.string() << " has no tensor '" << name << "'");
  }
  return it->second;
}

void WriteSafetensors(const std::filesystem::path& path,
                      const std::vector<NamedTensor>& tensors,
                      const std::map<std::string, std::string>& metadata) {
  std::vector<const NamedTensor*> order;
  std::set<std::string> names;
  for (const NamedTensor& tensor : tensors) {
    if (tensor.name == kMetadataKey || !names.insert(tensor.name).second) {
      VGGT_SLAM_THROW_INPUT("cannot write " << path.string()
                                            << ": tensor name '" << tensor.name
                                            << "' is reserved or repeated");
    }
    uint64_t num_bytes = DTypeSize(tensor.dtype);
    for (int64_t dim : tensor.shape) {
      if (dim < 0 || __builtin_mul_overflow(
                         num_bytes, static_cast<uint64_t>(dim), &num_bytes)) {
        VGGT_SLAM_THROW_INPUT("cannot write " << path.string() << ": tensor '"
                                              << tensor.name
                                              << "' has an invalid shape");
      }
    }
    if (num_bytes != tensor.bytes.size()) {
      VGGT_SLAM_THROW_INPUT("cannot write "
                            << path.string() << ": tensor '" << tensor.name
                            << "' has " << tensor.bytes.size()
                            << " bytes but its shape needs " << num_bytes);
    }
    order.push_back(&tensor);
  }
  // Larger dtypes first: with power-of-two sizes every offset is then a
  // multiple of its own dtype size.
  std::stable_sort(order.begin(),
                   order.end(),
                   [](const NamedTensor* a, const NamedTensor* b) {
                     return DTypeSize(a->dtype) > DTypeSize(b->dtype);
                   });

  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!metadata.empty()) header[kMetadataKey] = metadata;
  uint64_t offset = 0;
  for (const NamedTensor* tensor : order) {
    const uint64_t end = offset + tensor->bytes.size();
    header[tensor->name] = {{"dtype", DTypeName(tensor->dtype)},
                            {"shape", tensor->shape},
                            {"data_offsets", {offset, end}}};
    offset = end;
  }
  std::string text;
  try {
    text = header.dump();
  } catch (const nlohmann::json::exception& error) {
    VGGT_SLAM_THROW_INPUT("cannot write " << path.string()
                                          << ": a name is not valid UTF-8 ("
                                          << error.what() << ")");
  }
  text.append((8 - text.size() % 8) % 8, ' ');

  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        std::array<char, 8> length{};
        for (int i = 0; i < 8; ++i) {
          length[i] = static_cast<char>((text.size() >> (8 * i)) & 0xff);
        }
        out.write(length.data(), length.size());
        out.write(text.data(), static_cast<std::streamsize>(text.size()));
        for (const NamedTensor* tensor : order) {
          out.write(reinterpret_cast<const char*>(tensor->bytes.data()),
                    static_cast<std::streamsize>(tensor->bytes.size()));
        }
      },
      /*binary=*/true);
}

}  // namespace vggt_slam

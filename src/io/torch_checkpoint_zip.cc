// The zip container of torch.save files, read through libzip. The pickle
// inside is decoded by torch_checkpoint.cc; torch_checkpoint_no_zip.cc
// replaces this file in builds without libzip.
#include <zip.h>

#include <fstream>
#include <limits>
#include <optional>
#include <string_view>

#include "vggt_slam/io/torch_checkpoint.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {

// --- zip archive -------------------------------------------------------------

// Owns a libzip archive handle (closed without writing).
class ZipArchive {
 public:
  ZipArchive(zip_t* archive, std::string label, uint64_t archive_bytes)
      : archive_(archive),
        label_(std::move(label)),
        archive_bytes_(archive_bytes) {}
  ~ZipArchive() { zip_discard(archive_); }
  ZipArchive(const ZipArchive&) = delete;
  ZipArchive& operator=(const ZipArchive&) = delete;

  // The folder that holds data.pkl ("archive/", "<stem>/"): torch.save
  // writes exactly one.
  std::string FindPrefix() const {
    std::string prefix;
    const zip_int64_t count = zip_get_num_entries(archive_, 0);
    for (zip_int64_t i = 0; i < count; ++i) {
      const char* name = zip_get_name(archive_, i, 0);
      if (name == nullptr) continue;
      const std::string_view entry(name);
      const std::string_view suffix = "/data.pkl";
      if (entry.size() > suffix.size() &&
          entry.substr(entry.size() - suffix.size()) == suffix &&
          entry.find('/') == entry.size() - suffix.size()) {
        if (!prefix.empty()) {
          VGGT_SLAM_THROW_INPUT(label_ << ": archive has more than one "
                                          "data.pkl; not a torch.save file");
        }
        prefix = std::string(entry.substr(0, entry.size() - suffix.size() + 1));
      }
    }
    if (prefix.empty()) {
      VGGT_SLAM_THROW_INPUT(label_ << ": zip archive has no <folder>/data.pkl; "
                                      "not a torch.save checkpoint");
    }
    return prefix;
  }

  std::optional<zip_uint64_t> Find(const std::string& name) const {
    const zip_int64_t index = zip_name_locate(archive_, name.c_str(), 0);
    if (index < 0) return std::nullopt;
    return static_cast<zip_uint64_t>(index);
  }

  // Reads entry `name` whole, which makes libzip verify its CRC. When
  // `expected_bytes` is given the entry must have exactly that size; else it
  // may have at most `max_bytes`.
  std::string Read(const std::string& name,
                   std::optional<uint64_t> expected_bytes,
                   uint64_t max_bytes) const {
    const std::optional<zip_uint64_t> index = Find(name);
    if (!index)
      VGGT_SLAM_THROW_INPUT(label_ << ": archive has no record " << name);
    zip_stat_t stat;
    zip_stat_init(&stat);
    if (zip_stat_index(archive_, *index, 0, &stat) != 0 ||
        !(stat.valid & ZIP_STAT_SIZE) || !(stat.valid & ZIP_STAT_COMP_SIZE)) {
      VGGT_SLAM_THROW_INPUT(label_ << ": cannot read the size of record "
                                   << name);
    }
    if (expected_bytes && stat.size != *expected_bytes) {
      VGGT_SLAM_THROW_INPUT(label_ << ": record " << name << " has "
                                   << stat.size << " bytes but the pickle "
                                   << "declares " << *expected_bytes);
    }
    // Deflate cannot expand more than ~1032:1, so a larger claim is a lie
    // meant to make us allocate.
    if (stat.size > max_bytes || stat.comp_size > archive_bytes_ ||
        stat.size / 1032 > stat.comp_size + 1) {
      VGGT_SLAM_THROW_INPUT(label_ << ": record " << name << " claims "
                                   << stat.size << " bytes, which is too many");
    }
    zip_file_t* file = zip_fopen_index(archive_, *index, 0);
    if (file == nullptr) {
      VGGT_SLAM_THROW_INPUT(label_ << ": cannot open record " << name << ": "
                                   << zip_strerror(archive_));
    }
    std::string bytes(stat.size, '\0');
    uint64_t done = 0;
    std::string error;
    while (true) {
      // One read past the end returns 0 and triggers the CRC check.
      char spare;
      char* target = done < bytes.size() ? bytes.data() + done : &spare;
      const zip_uint64_t want = done < bytes.size() ? bytes.size() - done : 1;
      const zip_int64_t got = zip_fread(file, target, want);
      if (got < 0) {
        error = zip_file_strerror(file);
        break;
      }
      if (got == 0) break;
      if (done + got > bytes.size()) {
        error = "more data than its declared size";
        break;
      }
      done += got;
    }
    zip_fclose(file);
    if (error.empty() && done != bytes.size()) error = "data ends early";
    if (!error.empty()) {
      VGGT_SLAM_THROW_INPUT(label_ << ": record " << name
                                   << " is damaged: " << error);
    }
    return bytes;
  }

 private:
  zip_t* archive_;
  std::string label_;
  uint64_t archive_bytes_;  // the whole zip: no record can be larger
};

std::string ZipErrorText(int code) {
  zip_error_t error;
  zip_error_init_with_code(&error, code);
  std::string text = zip_error_strerror(&error);
  zip_error_fini(&error);
  return text;
}

// Torch's pre-1.6 format is a bare pickle stream; say so instead of "not a
// zip archive".
std::string FormatHint(std::string_view head) {
  if (!head.empty() && static_cast<uint8_t>(head[0]) == 0x80) {
    return " (this looks like the legacy torch.save format of PyTorch < 1.6, "
           "which is not supported: load and re-save it with a newer torch)";
  }
  return "";
}

std::shared_ptr<const TorchCheckpoint> ReadArchive(
    zip_t* handle,
    const std::string& label,
    uint64_t archive_bytes,
    const std::function<std::shared_ptr<const TorchCheckpoint>(
        const std::string&, const TorchCheckpoint::RecordReader&)>& load) {
  const ZipArchive archive(handle, label, archive_bytes);
  const std::string prefix = archive.FindPrefix();
  if (archive.Find(prefix + "byteorder")) {
    const std::string order = archive.Read(prefix + "byteorder", {}, 64);
    if (order.rfind("little", 0) != 0) {
      VGGT_SLAM_THROW_INPUT(label << ": byteorder is '" << order
                                  << "'; only little-endian checkpoints are "
                                     "supported");
    }
  }
  const std::string pickle =
      archive.Read(prefix + "data.pkl", {}, TorchCheckpoint::kMaxPickleBytes);
  return load(pickle, [&](const std::string& key, uint64_t num_bytes) {
    return archive.Read(prefix + "data/" + key,
                        num_bytes,
                        std::numeric_limits<uint64_t>::max());
  });
}

}  // namespace

std::shared_ptr<const TorchCheckpoint> TorchCheckpoint::Open(
    const std::filesystem::path& path) {
  RequireFile(path, "checkpoint");
  int code = 0;
  zip_t* handle = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
  if (handle == nullptr) {
    std::ifstream in(path, std::ios::binary);
    std::string head(1, '\0');
    in.read(head.data(), 1);
    head.resize(in.gcount());
    VGGT_SLAM_THROW_INPUT(path.string()
                          << " is not a readable zip archive ("
                          << ZipErrorText(code) << ")" << FormatHint(head));
  }
  return ReadArchive(
      handle,
      path.string(),
      std::filesystem::file_size(path),
      [&](const std::string& pickle, const RecordReader& records) {
        return FromPickle(pickle, records, path.string());
      });
}

std::shared_ptr<const TorchCheckpoint> TorchCheckpoint::FromBuffer(
    const std::string& zip_bytes, const std::string& label) {
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* source =
      zip_source_buffer_create(zip_bytes.data(), zip_bytes.size(), 0, &error);
  zip_t* handle =
      source == nullptr
          ? nullptr
          : zip_open_from_source(source, ZIP_RDONLY | ZIP_CHECKCONS, &error);
  if (handle == nullptr) {
    const std::string text = zip_error_strerror(&error);
    zip_error_fini(&error);
    if (source != nullptr) zip_source_free(source);
    VGGT_SLAM_THROW_INPUT(label << " is not a readable zip archive (" << text
                                << ")" << FormatHint(zip_bytes));
  }
  zip_error_fini(&error);
  return ReadArchive(
      handle,
      label,
      zip_bytes.size(),
      [&](const std::string& pickle, const RecordReader& records) {
        return FromPickle(pickle, records, label);
      });
}

}  // namespace vggt_slam

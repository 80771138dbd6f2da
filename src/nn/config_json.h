// The strict JSON reading shared by the model-config formats of src/nn
// (vggt_config.cc, salad_config.cc): every key optional, unknown keys and
// wrong types are InputErrors naming the key, so that a typo in a config is an
// error, not a silent default.
#pragma once

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "vggt_slam/nn/clip_text_config.h"
#include "vggt_slam/nn/vggt_config.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {

using Json = nlohmann::json;

// Sets *why (when given) and returns false, for Check() functions.
inline bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

// Walks one JSON object, reading known keys into fields; RejectUnknown()
// then refuses every key nobody asked for.
class ObjectReader {
 public:
  ObjectReader(const Json& object, std::string path, const std::string& label)
      : object_(object), path_(std::move(path)), label_(label) {
    if (!object_.is_object()) {
      VGGT_SLAM_THROW_INPUT(label_ << ": '" << path_
                                   << "' must be a JSON object");
    }
  }

  template <typename T>
  void Read(const std::string& key, T* value) {
    seen_.insert(key);
    const auto it = object_.find(key);
    if (it == object_.end()) return;
    try {
      if constexpr (std::is_same_v<T, int>) {
        if (!it->is_number_integer()) throw std::invalid_argument("");
      } else if constexpr (std::is_same_v<T, double>) {
        if (!it->is_number()) throw std::invalid_argument("");
      } else if constexpr (std::is_same_v<T, bool>) {
        if (!it->is_boolean()) throw std::invalid_argument("");
      } else if constexpr (std::is_same_v<T, std::string>) {
        if (!it->is_string()) throw std::invalid_argument("");
      }
      *value = it->get<T>();
    } catch (const std::exception&) {
      VGGT_SLAM_THROW_INPUT(label_ << ": '" << Key(key) << "' has the wrong "
                                   << "type (" << it->dump() << ")");
    }
  }

  template <size_t N>
  void ReadArray(const std::string& key, std::array<int, N>* value) {
    seen_.insert(key);
    const auto it = object_.find(key);
    if (it == object_.end()) return;
    if (!it->is_array() || it->size() != N) {
      VGGT_SLAM_THROW_INPUT(label_ << ": '" << Key(key) << "' must be an array "
                                   << "of " << N << " integers");
    }
    for (size_t i = 0; i < N; ++i) {
      if (!(*it)[i].is_number_integer()) {
        VGGT_SLAM_THROW_INPUT(label_ << ": '" << Key(key)
                                     << "' must hold integers");
      }
      (*value)[i] = (*it)[i].get<int>();
    }
  }

  // An array of strings; replaces *value when the key is present.
  void ReadStrings(const std::string& key, std::vector<std::string>* value) {
    seen_.insert(key);
    const auto it = object_.find(key);
    if (it == object_.end()) return;
    if (!it->is_array()) {
      VGGT_SLAM_THROW_INPUT(label_ << ": '" << Key(key)
                                   << "' must be an array of strings");
    }
    value->clear();
    for (const Json& item : *it) {
      if (!item.is_string()) {
        VGGT_SLAM_THROW_INPUT(label_ << ": '" << Key(key)
                                     << "' must hold strings");
      }
      value->push_back(item.get<std::string>());
    }
  }

  // Returns nullptr when the key is absent.
  const Json* Child(const std::string& key) {
    seen_.insert(key);
    const auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }

  std::string Key(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  void RejectUnknown() const {
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      if (!seen_.count(it.key())) {
        VGGT_SLAM_THROW_INPUT(label_ << ": unknown key '" << Key(it.key())
                                     << "'");
      }
    }
  }

 private:
  const Json& object_;
  std::string path_;
  const std::string& label_;
  std::set<std::string> seen_;
};

// Json::parse with an InputError naming `label`.
Json ParseConfigJson(const std::string& json_text, const std::string& label);

// The whole text of a config file; InputError when it cannot be read.
std::string ReadConfigFile(const std::filesystem::path& path);

// Reads the "format" key (default: `expected`) and refuses any other value.
void CheckConfigFormat(ObjectReader* reader,
                       const std::string& expected,
                       const std::string& label);

// {"file_name", "url", "sha256"} under `key`.
template <typename WeightsInfo>
void ReadWeightsInfo(ObjectReader* reader,
                     const std::string& key,
                     const std::string& label,
                     WeightsInfo* weights) {
  if (const Json* json = reader->Child(key)) {
    ObjectReader w(*json, reader->Key(key), label);
    w.Read("file_name", &weights->file_name);
    w.Read("url", &weights->url);
    w.Read("sha256", &weights->sha256);
    w.RejectUnknown();
  }
}

template <typename WeightsInfo>
Json WeightsInfoToJson(const WeightsInfo& weights) {
  return Json{{"file_name", weights.file_name},
              {"url", weights.url},
              {"sha256", weights.sha256}};
}

// The keys of a ClipTextConfig, read from / written into a "text" object
// (RejectUnknown is left to the caller, which may read more keys).
void ReadClipTextKeys(ObjectReader* reader, ClipTextConfig* config);
Json ClipTextConfigToJson(const ClipTextConfig& config);

// The DINOv2 ViT keys of VitConfig (an object at `path`).
void ReadVitConfig(const Json& json,
                   const std::string& path,
                   const std::string& label,
                   VitConfig* config);
Json VitConfigToJson(const VitConfig& config);

}  // namespace vggt_slam::nn

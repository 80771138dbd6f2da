// `vggt-slam retrieve` (docs/cli.md): SALAD descriptors of every image of a
// folder and, for each image, its nearest other images by L2 distance, the
// quantity METHOD.md §5 compares with lc_threshold. Useful on its own for
// tuning that threshold on a dataset.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/nn/salad.h"

namespace vggt_slam {

struct ImageRetrievalOptions {
  std::filesystem::path image_path;  // folder of images (sorted by name)
  // Neighbours JSON (see ImageNeighborsToJson); empty: not written.
  std::filesystem::path output_path;
  // Descriptors as safetensors ("descriptors" (N, D) F32, metadata "images"
  // = JSON array of the names, "model"); empty: not written.
  std::filesystem::path descriptors_path;
  int top_k = 5;       // neighbours listed per image
  SaladOptions salad;  // the network

  bool Check(std::string* why) const;
};

struct ImageMatch {
  int image = -1;       // index into ImageNeighbors::images
  double distance = 0;  // L2 distance between the two descriptors
};

struct ImageNeighbors {
  std::vector<std::string> images;  // file names, in folder order
  // Per image, its nearest other images, nearest first (ties: lower index).
  std::vector<std::vector<ImageMatch>> matches;
};

// For every row of `descriptors`, up to `top_k` nearest other rows, searched
// with DescriptorDatabase (each row stored as its own submap, the query's
// own excluded). Throws InputError when top_k < 1.
std::vector<std::vector<ImageMatch>> FindImageNeighbors(
    const DescriptorMatrix& descriptors, int top_k);

// {"images": [names...], "neighbors": [{"query": name, "matches":
// [{"image": name, "distance": d}, ...]}, ...]}, one entry per image in
// order, matches sorted by distance.
std::string ImageNeighborsToJson(const ImageNeighbors& neighbors);

// The whole command: lists and decodes the images, describes them with
// SALAD, finds the neighbours and writes the requested files atomically.
// Throws InputError for a missing folder, undecodable images, bad weights or
// options.
ImageNeighbors RetrieveImages(const ImageRetrievalOptions& options);

}  // namespace vggt_slam

#include "vggt_slam/frontend/retrieval.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <tuple>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

constexpr int kDim = 8;

// A unit vector in the plane of axes 0 and `axis` at `angle_rad` from axis 0:
// its L2 distance to e0 is the chord 2 sin(angle / 2).
Eigen::RowVectorXf AtAngle(double angle_rad, int axis = 1) {
  Eigen::RowVectorXf v = Eigen::RowVectorXf::Zero(kDim);
  v[0] = static_cast<float>(std::cos(angle_rad));
  v[axis] = static_cast<float>(std::sin(angle_rad));
  return v;
}

// The angle whose chord is `distance`.
double AngleFor(double distance) { return 2 * std::asin(distance / 2); }

DescriptorMatrix Rows(const std::vector<Eigen::RowVectorXf>& rows) {
  DescriptorMatrix matrix(rows.size(), kDim);
  for (size_t i = 0; i < rows.size(); ++i) matrix.row(i) = rows[i];
  return matrix;
}

// Far from e0 (distance sqrt(2)): never a candidate for queries near e0.
Eigen::RowVectorXf Far(int axis) {
  Eigen::RowVectorXf v = Eigen::RowVectorXf::Zero(kDim);
  v[axis] = 1;
  return v;
}

TEST(DescriptorDatabase, SkipsTheQuerySubmapAndThePreviousOne) {
  DescriptorDatabase database(kDim);
  database.AddSubmap(0, Rows({Far(3), AtAngle(AngleFor(0.5))}));
  database.AddSubmap(1, Rows({AtAngle(AngleFor(0.3)), Far(4)}));
  database.AddSubmap(2, Rows({AtAngle(0), Far(5)}));  // identical to query
  const DescriptorMatrix query = Rows({AtAngle(0)});

  // Submap 3 is new: submap 2 is the immediately previous one.
  auto candidates = database.FindLoopCandidates(3, query);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].submap_index, 1);
  EXPECT_EQ(candidates[0].frame_index, 0);
  EXPECT_EQ(candidates[0].query_frame, 0);
  EXPECT_NEAR(candidates[0].distance, 0.3, 1e-6);

  // Querying for submap 2 itself (already stored): skip 2 and 1.
  candidates = database.FindLoopCandidates(2, query);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].submap_index, 0);
  EXPECT_EQ(candidates[0].frame_index, 1);
  EXPECT_NEAR(candidates[0].distance, 0.5, 1e-6);
}

TEST(DescriptorDatabase, PreviousMeansPreviousRegularSubmap) {
  // Submap 2 was a loop-closure submap and never stored, so for query
  // submap 4 the previous regular submap is 3, and 1 is eligible.
  DescriptorDatabase database(kDim);
  database.AddSubmap(0, Rows({AtAngle(AngleFor(0.6))}));
  database.AddSubmap(1, Rows({AtAngle(AngleFor(0.4))}));
  database.AddSubmap(3, Rows({AtAngle(0)}));
  const auto candidates = database.FindLoopCandidates(4, Rows({AtAngle(0)}));
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].submap_index, 1);
  EXPECT_NEAR(candidates[0].distance, 0.4, 1e-6);
}

TEST(DescriptorDatabase, NothingToRetrieveInTheFirstSubmaps) {
  DescriptorDatabase database(kDim);
  EXPECT_TRUE(database.FindLoopCandidates(0, Rows({AtAngle(0)})).empty());
  database.AddSubmap(0, Rows({AtAngle(0)}));
  // Submap 1's only earlier submap is its immediate predecessor.
  EXPECT_TRUE(database.FindLoopCandidates(1, Rows({AtAngle(0)})).empty());
}

// A database whose only eligible keyframe (submap 0) lies at `distance`
// from e0; submap 1 is the query's predecessor.
std::vector<LoopCandidate> RetrieveAt(double distance,
                                      const RetrievalOptions& options) {
  DescriptorDatabase database(kDim, options);
  database.AddSubmap(0, Rows({AtAngle(AngleFor(distance))}));
  database.AddSubmap(1, Rows({Far(3)}));
  return database.FindLoopCandidates(2, Rows({AtAngle(0)}));
}

TEST(DescriptorDatabase, DistanceMustBeBelowTheThreshold) {
  const RetrievalOptions defaults;  // lc_threshold 0.95
  ASSERT_EQ(RetrieveAt(0.94, defaults).size(), 1u);
  EXPECT_NEAR(RetrieveAt(0.94, defaults)[0].distance, 0.94, 1e-6);
  EXPECT_TRUE(RetrieveAt(0.96, defaults).empty());

  // Strictly below: a threshold equal to the distance rejects it.
  RetrievalOptions options;
  options.lc_threshold = RetrieveAt(0.5, defaults).at(0).distance;
  EXPECT_TRUE(RetrieveAt(0.5, options).empty());
  options.lc_threshold = std::nextafter(options.lc_threshold, 1.0);
  EXPECT_EQ(RetrieveAt(0.5, options).size(), 1u);
}

TEST(DescriptorDatabase, KeepsTheBestMaxLoopsCandidates) {
  // Query frame i has its own match in submap 0 at distance d[i].
  const std::vector<double> distances = {0.4, 0.1, 0.9, 0.2, 0.3};
  const auto build = [&](const RetrievalOptions& options) {
    auto database = std::make_unique<DescriptorDatabase>(kDim, options);
    std::vector<Eigen::RowVectorXf> stored, queries;
    for (size_t i = 0; i < distances.size(); ++i) {
      // Frame i lives in the plane of axes (0, i+1) rotated onto axis i+2
      // so that different query frames do not see each other's matches.
      Eigen::RowVectorXf query = Eigen::RowVectorXf::Zero(kDim);
      query[i + 1] = 1;
      Eigen::RowVectorXf match = Eigen::RowVectorXf::Zero(kDim);
      const double angle = AngleFor(distances[i]);
      match[i + 1] = static_cast<float>(std::cos(angle));
      match[0] = static_cast<float>(std::sin(angle));
      queries.push_back(query);
      stored.push_back(match);
    }
    database->AddSubmap(0, Rows(stored));
    database->AddSubmap(1, Rows({Far(7)}));
    return std::make_pair(std::move(database), Rows(queries));
  };
  RetrievalOptions options;
  options.lc_threshold = 0.95;
  options.max_loops = 3;
  auto [database, queries] = build(options);
  const auto best3 = database->FindLoopCandidates(2, queries);
  ASSERT_EQ(best3.size(), 3u);
  EXPECT_EQ(best3[0].query_frame, 1);
  EXPECT_EQ(best3[1].query_frame, 3);
  EXPECT_EQ(best3[2].query_frame, 4);
  EXPECT_NEAR(best3[0].distance, 0.1, 1e-6);
  EXPECT_NEAR(best3[2].distance, 0.3, 1e-6);
  for (const LoopCandidate& candidate : best3) {
    EXPECT_EQ(candidate.frame_index, candidate.query_frame);
  }

  options.max_loops = 1;  // the default
  auto one = build(options);
  const auto best1 = one.first->FindLoopCandidates(2, one.second);
  ASSERT_EQ(best1.size(), 1u);
  EXPECT_EQ(best1[0].query_frame, 1);

  options.max_loops = 10;
  options.lc_threshold = 0.5;  // leaves 4 of the 5
  auto all = build(options);
  EXPECT_EQ(all.first->FindLoopCandidates(2, all.second).size(), 4u);

  options.max_loops = 0;
  auto none = build(options);
  EXPECT_TRUE(none.first->FindLoopCandidates(2, none.second).empty());
}

TEST(DescriptorDatabase, TiesGoToTheEarliestKeyframeAndQueryFrame) {
  // The same descriptor stored 12 times (as an overlap frame is stored in
  // two submaps), beyond what the first FLANN window returns; plus the
  // query's predecessor with 5 rows that would otherwise fill the window.
  DescriptorDatabase database(kDim);
  const Eigen::RowVectorXf match = AtAngle(AngleFor(0.25));
  database.AddSubmap(0, Rows({Far(2), Far(3), match}));
  for (int submap = 1; submap <= 5; ++submap) {
    database.AddSubmap(submap, Rows({match, Far(4), match}));
  }
  database.AddSubmap(6, Rows({match, match, match, AtAngle(0), match}));
  const DescriptorMatrix queries = Rows({Far(5), AtAngle(0), AtAngle(0)});
  const auto candidates = database.FindLoopCandidates(7, queries);
  ASSERT_EQ(candidates.size(), 1u);
  EXPECT_EQ(candidates[0].query_frame, 1);
  EXPECT_EQ(candidates[0].submap_index, 0);
  EXPECT_EQ(candidates[0].frame_index, 2);

  const auto nearest = database.Nearest(AtAngle(0), 4, {6});
  ASSERT_EQ(nearest.size(), 4u);
  EXPECT_EQ(nearest[0].submap_index, 0);
  EXPECT_EQ(nearest[1].submap_index, 1);
  EXPECT_EQ(nearest[1].frame_index, 0);
  EXPECT_EQ(nearest[2].submap_index, 1);
  EXPECT_EQ(nearest[2].frame_index, 2);
  EXPECT_EQ(nearest[3].submap_index, 2);
  for (const LoopCandidate& candidate : nearest) {
    EXPECT_EQ(candidate.distance, nearest[0].distance);
  }
}

// Brute force in double over every stored row, as the reference.
std::vector<std::tuple<double, int, int>> BruteForce(
    const std::vector<DescriptorMatrix>& submaps,
    const Eigen::RowVectorXf& query,
    const std::vector<int>& excluded) {
  std::vector<std::tuple<double, int, int>> all;
  for (int s = 0; s < static_cast<int>(submaps.size()); ++s) {
    if (std::find(excluded.begin(), excluded.end(), s) != excluded.end()) {
      continue;
    }
    for (int r = 0; r < submaps[s].rows(); ++r) {
      all.emplace_back(
          (submaps[s].row(r).cast<double>() - query.cast<double>()).norm(),
          s,
          r);
    }
  }
  std::sort(all.begin(), all.end());
  return all;
}

// Random SALAD-sized descriptors around a few "places", L2-normalised.
std::vector<DescriptorMatrix> RandomSubmaps(int count,
                                            int frames,
                                            int dim,
                                            uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  std::vector<Eigen::RowVectorXf> places(5, Eigen::RowVectorXf(dim));
  for (auto& place : places) {
    for (int i = 0; i < dim; ++i) place[i] = normal(rng);
  }
  std::vector<DescriptorMatrix> submaps;
  for (int s = 0; s < count; ++s) {
    DescriptorMatrix block(frames, dim);
    for (int r = 0; r < frames; ++r) {
      for (int i = 0; i < dim; ++i) {
        block(r, i) = places[(s + r) % places.size()][i] + 0.7f * normal(rng);
      }
      block.row(r).normalize();
    }
    submaps.push_back(block);
  }
  return submaps;
}

TEST(DescriptorDatabase, ExactSearchMatchesBruteForceAt8448Dimensions) {
  const int dim = 8448;
  const auto submaps = RandomSubmaps(12, 17, dim, 7);
  DescriptorDatabase database(dim);
  for (int s = 0; s < 12; ++s) database.AddSubmap(s, submaps[s]);
  EXPECT_EQ(database.size(), 12 * 17);
  EXPECT_FALSE(database.approximate());
  const auto queries = RandomSubmaps(1, 6, dim, 99)[0];
  for (int q = 0; q < queries.rows(); ++q) {
    const std::vector<int> excluded = {3, 11};
    const auto got = database.Nearest(queries.row(q), 5, excluded);
    const auto want = BruteForce(submaps, queries.row(q), excluded);
    ASSERT_EQ(got.size(), 5u);
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(got[i].distance, std::get<0>(want[i]), 1e-9);
      EXPECT_EQ(got[i].submap_index, std::get<1>(want[i]));
      EXPECT_EQ(got[i].frame_index, std::get<2>(want[i]));
    }
  }
}

TEST(DescriptorDatabase, SwitchesToTheApproximateIndexAboveTheLimit) {
  const int dim = 64;
  const auto submaps = RandomSubmaps(10, 8, dim, 3);
  RetrievalOptions options;
  options.exact_search_max_size = 40;
  // More checks than points: the kd-trees then visit everything, so the
  // approximate index must give the exact answer.
  options.approximate_checks = 1000;
  DescriptorDatabase database(dim, options);
  for (int s = 0; s < 10; ++s) {
    database.AddSubmap(s, submaps[s]);
    EXPECT_EQ(database.approximate(), database.size() > 40) << s;
  }
  const auto queries = RandomSubmaps(1, 5, dim, 42)[0];
  for (int q = 0; q < queries.rows(); ++q) {
    const auto got = database.Nearest(queries.row(q), 3, {9});
    const auto want = BruteForce(submaps, queries.row(q), {9});
    ASSERT_EQ(got.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(got[i].submap_index, std::get<1>(want[i]));
      EXPECT_EQ(got[i].frame_index, std::get<2>(want[i]));
    }
  }
}

TEST(DescriptorDatabase, RejectsBadInput) {
  DescriptorDatabase database(kDim);
  EXPECT_THROW(database.AddSubmap(0, DescriptorMatrix::Zero(2, kDim + 1)),
               InputError);
  DescriptorMatrix nan = DescriptorMatrix::Zero(1, kDim);
  nan(0, 3) = std::nanf("");
  EXPECT_THROW(database.AddSubmap(0, nan), InputError);
  database.AddSubmap(4, Rows({AtAngle(0)}));
  EXPECT_THROW(database.AddSubmap(4, Rows({AtAngle(0)})), InputError);
  EXPECT_THROW(database.AddSubmap(2, Rows({AtAngle(0)})), InputError);
  EXPECT_THROW(database.FindLoopCandidates(5, DescriptorMatrix::Zero(1, 3)),
               InputError);
  EXPECT_THROW(DescriptorDatabase(0), InputError);

  RetrievalOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why));
  options.lc_threshold = -1;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("lc_threshold"), std::string::npos);
  EXPECT_THROW(DescriptorDatabase(kDim, options), InputError);
  options = RetrievalOptions();
  options.max_loops = -1;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("max_loops"), std::string::npos);
}

}  // namespace
}  // namespace vggt_slam

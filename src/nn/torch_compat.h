// The one place where libtorch version differences live (STYLE.md: one shim
// header per library). Everything in src/nn includes ATen through here.
//
//   libtorch >= 2.0: at::scaled_dot_product_attention (fused kernels, flash
//                    attention on CUDA).
//   libtorch 1.13:   an explicit softmax(q k^T / sqrt(d)) v, chunked over the
//                    queries so that no full N x N score matrix exists at once.
#pragma once

#include <ATen/ATen.h>
#include <torch/version.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace vggt_slam::nn {

#if TORCH_VERSION_MAJOR >= 2
inline constexpr bool kHasFusedAttention = true;
#else
inline constexpr bool kHasFusedAttention = false;
#endif

// Bytes of attention scores the explicit fallback may hold per query chunk.
// Kept below glibc's largest mmap threshold (32 MiB) so that the chunks are
// recycled from the heap: fresh mmap'ed buffers of a few hundred MiB per
// chunk cost more in page faults than the matmuls themselves.
inline constexpr int64_t kAttentionScoreBudgetBytes = int64_t{16} << 20;

// Warns once per process that the slower explicit attention is in use.
void WarnExplicitAttentionOnce();

// Makes glibc's malloc keep tensor-sized buffers (up to 32 MiB) on the heap
// and not return freed memory below 1 GiB to the system, once per process.
// By default every buffer above 128 KiB is a fresh mmap that the kernel must
// zero-fill on first touch; measured here, that page-fault traffic cost more
// CPU time than the network itself (tiny model: 84 s -> 14 s). No-op on
// other C libraries.
void KeepTensorBuffersOnHeap();

// softmax(q k^T / sqrt(head_dim)) v over the last two dims of
// (batch, heads, tokens, head_dim) tensors, computed the way the reference
// generated its fixtures on torch 1.13: (q * d^-0.5) @ k^T, softmax, @ v.
inline at::Tensor ExplicitAttention(const at::Tensor& q,
                                    const at::Tensor& k,
                                    const at::Tensor& v) {
  const double scale = std::pow(static_cast<double>(q.size(-1)), -0.5);
  const int64_t num_queries = q.size(-2);
  const int64_t num_keys = k.size(-2);
  const int64_t chunk = std::max<int64_t>(
      1, kAttentionScoreBudgetBytes / std::max<int64_t>(num_keys * 4, 1));
  auto attend = [&](const at::Tensor& q_part,
                    const at::Tensor& k_part,
                    const at::Tensor& v_part) {
    // For bf16/fp16 the CPU and CUDA softmax kernels accumulate in float32
    // internally; keeping the scores in the low-precision dtype avoids
    // float32 copies of the largest tensor of the whole network.
    return at::matmul(
        at::softmax(at::matmul(q_part * scale, k_part.transpose(-2, -1)), -1),
        v_part);
  };
  // Whole (batch, head) slices where a slice's scores fit the budget (frame
  // attention), otherwise query chunks of one slice at a time (global
  // attention): many queries of one head per matmul rather than a few
  // queries of every head, which re-read all the keys for every handful of
  // queries and made global attention over 17 frames several times slower
  // than its FLOP count.
  const int64_t head_dim = q.size(-1);
  const at::Tensor q_slices = q.reshape({-1, num_queries, head_dim});
  const at::Tensor k_slices = k.reshape({-1, num_keys, head_dim});
  const at::Tensor v_slices = v.reshape({-1, num_keys, v.size(-1)});
  const int64_t num_slices = q_slices.size(0);
  const int64_t slices_per_call = std::max<int64_t>(1, chunk / num_queries);
  std::vector<at::Tensor> groups;
  for (int64_t s = 0; s < num_slices; s += slices_per_call) {
    const int64_t count = std::min(slices_per_call, num_slices - s);
    const at::Tensor q_group = q_slices.narrow(0, s, count);
    const at::Tensor k_group = k_slices.narrow(0, s, count);
    const at::Tensor v_group = v_slices.narrow(0, s, count);
    std::vector<at::Tensor> parts;
    for (int64_t begin = 0; begin < num_queries; begin += chunk) {
      parts.push_back(
          attend(q_group.narrow(1, begin, std::min(chunk, num_queries - begin)),
                 k_group,
                 v_group));
    }
    groups.push_back(at::cat(parts, 1));
  }
  std::vector<int64_t> shape = q.sizes().vec();
  shape.back() = v.size(-1);
  return at::cat(groups, 0).reshape(shape);
}

// The attention used by every block: fused where libtorch has it.
inline at::Tensor ScaledDotProductAttention(const at::Tensor& q,
                                            const at::Tensor& k,
                                            const at::Tensor& v) {
#if TORCH_VERSION_MAJOR >= 2
  return at::scaled_dot_product_attention(q, k, v);
#else
  WarnExplicitAttentionOnce();
  return ExplicitAttention(q, k, v);
#endif
}

// softmax(q k^T / sqrt(head_dim) + mask) v with an additive (Nq, Nk) mask in
// q's dtype (the text tower's causal mask: short sequences, so the explicit
// form needs no chunking).
inline at::Tensor MaskedScaledDotProductAttention(const at::Tensor& q,
                                                  const at::Tensor& k,
                                                  const at::Tensor& v,
                                                  const at::Tensor& mask) {
#if TORCH_VERSION_MAJOR >= 2
  return at::scaled_dot_product_attention(q, k, v, mask);
#else
  WarnExplicitAttentionOnce();
  const double scale = std::pow(static_cast<double>(q.size(-1)), -0.5);
  return at::matmul(
      at::softmax(at::matmul(q * scale, k.transpose(-2, -1)) + mask, -1), v);
#endif
}

}  // namespace vggt_slam::nn

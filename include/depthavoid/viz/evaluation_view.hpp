#pragma once
// The picture of a corridor evaluation (depthavoid/core/evaluation.hpp, docs/evaluate.md): the rays
// of one model on the left image, coloured by outcome, with a legend of the counts below it.
//
// Threads: a free function that only reads its arguments and returns a new image.

#include <cstddef>

#include <opencv2/core.hpp>

#include "depthavoid/core/evaluation.hpp"

namespace depthavoid {

/// BGR picture of the rays of `evaluation.models[model_index]` on `left` (8-bit gray, BGR or
/// BGRA, the evaluated image's size), dimmed: free where the ground truth is free and observable
/// green, false free red (ringed white), missed (ground truth free and observable, library not
/// free) orange, blocked in both a grey dot, free where the ground truth cannot tell a green
/// ring; not free where it cannot tell is not marked. Below the image: the model, r, τ, z_near,
/// recall, false free and the count of each outcome. Throws Error for an empty image, another
/// size than the rays' or a model index out of range.
cv::Mat render_evaluation(const cv::Mat& left, const PairEvaluation& evaluation, std::size_t model_index);

}  // namespace depthavoid

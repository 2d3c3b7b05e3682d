// Gains in messages, reports and JSON: one rule for how a gain matrix is said.
#include <gtest/gtest.h>

#include "core/format.hpp"
#include "core/types.hpp"

namespace uvs {
namespace {

TEST(FormatGain, ScalarDiagonalOrRows) {
  MatrixNd Kv = 2.0 * MatrixNd::Identity(3, 3);
  EXPECT_EQ(ShapeOf(Kv), GainShape::kScalar);
  EXPECT_EQ(FormatGain(Kv), "2");
  Kv(1, 1) = 0.5;
  EXPECT_EQ(ShapeOf(Kv), GainShape::kDiagonal);
  EXPECT_EQ(FormatGain(Kv), "[2, 0.5, 2]");
  Eigen::Matrix2d Kp;
  Kp << 4e-5, 1e-6, 1e-6, 3e-5;
  EXPECT_EQ(ShapeOf(Kp), GainShape::kFull);
  EXPECT_EQ(FormatGain(Kp, 3), "[[4e-05, 1e-06], [1e-06, 3e-05]]");
  EXPECT_EQ(FormatGain(MatrixNd(0, 0)), "-");
}

}  // namespace
}  // namespace uvs

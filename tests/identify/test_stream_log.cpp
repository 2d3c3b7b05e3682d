// The two-stream log readers (issue 18): plain and ROS flavours read to the same streams,
// joints reordered by name, and every bad log an InputError naming its file, line and column.

#include <gtest/gtest.h>

#include "identify/stream_log_io.hpp"
#include "io/errors.hpp"
#include "tests/common/files.hpp"

namespace uvs {
namespace {

// The InputError a read throws (fails the test when none).
template <class F> InputError ErrorOf(F read) {
  try {
    read();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError";
  return InputError("", 0, "", "", "");
}

const char* kPlainJoints =
    "t,q1,q2\n"
    "0.000,0.10,0.20\n"
    "0.001,0.11,0.21\n"
    "0.002,0.12,0.22\n";

// The same, as `rostopic echo -p /joint_states` writes it, the joints listed in another order.
const char* kRosJoints =
    "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.name0,field.name1,"
    "field.position0,field.position1,field.velocity0,field.velocity1\n"
    "1000500,1,0,,elbow,shoulder,0.20,0.10,0,0\n"
    "2000500,2,1000000,,elbow,shoulder,0.21,0.11,0,0\n"
    "3000500,3,2000000,,shoulder,elbow,0.12,0.22,0,0\n";

TEST(StreamLog, RosJointStatesReadAsThePlainLogWithJointsOrderedByName) {
  StreamReadReport plain_rep, ros_rep;
  const JointStream plain = ReadJointLog(WriteTempFile("uvs_stream_", kPlainJoints), 2, {}, &plain_rep);
  const JointStream ros = ReadJointLog(WriteTempFile("uvs_stream_", kRosJoints), 2, {"shoulder", "elbow"}, &ros_rep);
  EXPECT_EQ(plain_rep.flavour, "plain (t, q1..q2)");
  EXPECT_EQ(ros_rep.flavour, "ROS joint_states (time from field.header.stamp)");
  EXPECT_TRUE(ros_rep.warnings.empty());
  ASSERT_EQ(ros.t.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(ros.t[k], plain.t[k], 1e-15);
    EXPECT_EQ(ros.q[k], plain.q[k]) << k;  // row 3 lists shoulder first: reordered by name
  }
}

TEST(StreamLog, RosJointStatesWithoutStampOrNames) {
  // %time only: the receipt time, with a warning; no names given: the file's order, a warning.
  const std::string text =
      "%time,field.name0,field.position0\n"
      "1000000000,j1,0.5\n"
      "1002000000,j1,0.6\n";
  StreamReadReport rep;
  const JointStream js = ReadJointLog(WriteTempFile("uvs_stream_", text), 1, {}, &rep);
  EXPECT_EQ(rep.time_column, "%time");
  ASSERT_EQ(rep.warnings.size(), 2u);
  EXPECT_NE(rep.warnings[0].find("receipt time"), std::string::npos);
  EXPECT_NEAR(js.t[1] - js.t[0], 2e-3, 1e-9);
  // A name that is not in a row: an error naming the line.
  const std::string path = WriteTempFile("uvs_stream_", kRosJoints);
  const InputError e = ErrorOf([&] { ReadJointLog(path, 2, {"shoulder", "wrist"}, nullptr); });
  EXPECT_EQ(e.line(), 2);
  EXPECT_EQ(e.key(), "field.name*");
  EXPECT_NE(std::string(e.what()).find("'wrist'"), std::string::npos) << e.what();
}

TEST(StreamLog, PixelsPlainAndRosAgreeAndAnEmptyPairIsMissing) {
  const std::string plain =
      "t,u1,v1,u2,v2\n"
      "0.0,100,200,300,400\n"
      "0.5,,,310,410\n";
  const std::string ros =
      "%time,field.header.stamp,u1,v1,u2,v2\n"
      "7,0,100,200,300,400\n"
      "9,500000000,,,310,410\n";
  StreamReadReport rp, rr;
  const ImageStream a = ReadPixelLog(WriteTempFile("uvs_stream_", plain), 2, "", "", &rp);
  const ImageStream b = ReadPixelLog(WriteTempFile("uvs_stream_", ros), 2, "", "", &rr);
  EXPECT_EQ(rr.time_column, "field.header.stamp");
  ASSERT_EQ(a.t.size(), 2u);
  EXPECT_EQ(a.t, b.t);
  EXPECT_TRUE(std::isnan(a.pixels[1](0)) && std::isnan(a.pixels[1](1)));
  EXPECT_TRUE(std::isnan(b.pixels[1](0)));
  EXPECT_EQ(a.pixels[1](2), 310.0);
  EXPECT_EQ(b.pixels[0], a.pixels[0]);
}

TEST(StreamLog, BadLogsNameFileLineAndColumn) {
  {  // time not increasing
    const std::string path = WriteTempFile("uvs_stream_", "t,q1\n0,1\n0.1,1\n0.1,1\n");
    const InputError e = ErrorOf([&] { ReadJointLog(path, 1, {}, nullptr); });
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), 4);
    EXPECT_EQ(e.key(), "t");
    EXPECT_NE(e.expected().find("strictly increasing"), std::string::npos);
  }
  {  // half-empty pixel pair
    const std::string path = WriteTempFile("uvs_stream_", "t,u1,v1\n0,1,2\n0.1,5,\n");
    const InputError e = ErrorOf([&] { ReadPixelLog(path, 1, "", "", nullptr); });
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.key(), "v1");
  }
  {  // a non-unit quaternion
    const std::string path = WriteTempFile("uvs_stream_", "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n0.1,0,0,0,0,0,0.01,1\n");
    const InputError e = ErrorOf([&] { ReadPoseLog(path, nullptr); });
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.key(), "qx,qy,qz,qw");
  }
  {  // no overlap in time with the joints
    const std::string path = WriteTempFile("uvs_stream_", "t,u1,v1\n10,1,2\n11,1,2\n");
    const ImageStream im = ReadPixelLog(path, 1, "", "", nullptr);
    const InputError e = ErrorOf([&] { CheckTimeOverlap(path, im, 0.0, 5.0, 0.0, 0.3); });
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.key(), "t");
    EXPECT_NO_THROW(CheckTimeOverlap(path, im, 0.0, 10.0, 0.0, 0.3));
  }
  {  // a missing joint column
    const std::string path = WriteTempFile("uvs_stream_", "t,q1\n0,1\n0.1,1\n");
    const InputError e = ErrorOf([&] { ReadJointLog(path, 2, {}, nullptr); });
    EXPECT_EQ(e.line(), 1);
    EXPECT_EQ(e.key(), "q2");
  }
  {  // ROS positions but not as many as the robot's joints, and no names to choose
    const std::string path = WriteTempFile("uvs_stream_", "field.header.stamp,field.name0,field.position0\n0,a,1\n1,a,2\n");
    EXPECT_THROW(ReadJointLog(path, 2, {}, nullptr), InputError);
  }
}

TEST(StreamLog, PosesAreReadWithUnitQuaternions) {
  StreamReadReport rep;
  const PoseStream ps =
      ReadPoseLog(WriteTempFile("uvs_stream_", "t,x,y,z,qx,qy,qz,qw\n0,1,2,3,0,0,0,1\n0.1,1,2,3,0,0,0.70710678118,0.70710678118\n"), &rep);
  ASSERT_EQ(ps.t.size(), 2u);
  EXPECT_EQ(ps.position[0], Vector3d(1, 2, 3));
  EXPECT_NEAR(ps.orientation[1].norm(), 1.0, 1e-15);
  EXPECT_NEAR(ps.orientation[1].z(), std::sqrt(0.5), 1e-9);
}

}  // namespace
}  // namespace uvs

// Fuzz target: the two-stream logs of `uvs identify --joints/--poses/--pixels`
// (identify/stream_log_io.hpp), each input read by every reader: joints (2 joints, in the
// file's order and by the names shoulder, elbow), pixels (2 points, the default columns u1,
// v1.. and px_u1, px_v1..), tool poses. Plain and ROS flavours are told apart by the header,
// so one input reaches either. InputError is the expected answer to a bad log; what a reader
// returns must keep the promises identify relies on: one value per stamp, strictly increasing
// stamps, n angles or 2p pixels a row, unit quaternions.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.hpp"
#include "identify/stream_log_io.hpp"
#include "io/errors.hpp"

namespace {

void CheckStamps(const std::vector<double>& t, std::size_t values) {
  if (t.size() != values) std::abort();
  for (std::size_t k = 0; k < t.size(); ++k)
    if (!std::isfinite(t[k]) || (k > 0 && !(t[k] > t[k - 1]))) std::abort();
}

template <class Read> void Try(Read read) {
  try {
    uvs::StreamReadReport report;
    read(&report);
  } catch (const uvs::InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > uvs::fuzz::kMaxInput) return 0;
  const std::string path = uvs::fuzz::WriteInput("stream.csv", data, size);
  for (const std::vector<std::string>& names : {std::vector<std::string>{}, std::vector<std::string>{"shoulder", "elbow"}})
    Try([&](uvs::StreamReadReport* r) {
      const uvs::JointStream js = uvs::ReadJointLog(path, 2, names, r);
      CheckStamps(js.t, js.q.size());
      for (const Eigen::VectorXd& q : js.q)
        if (q.size() != 2) std::abort();
    });
  for (const char* prefix : {"", "px_"})  // "": the default columns u1, v1 ..
    Try([&](uvs::StreamReadReport* r) {
      const std::string u = *prefix ? std::string(prefix) + "u" : "", v = *prefix ? std::string(prefix) + "v" : "";
      const uvs::ImageStream is = uvs::ReadPixelLog(path, 2, u, v, r);
      CheckStamps(is.t, is.pixels.size());
      for (const Eigen::VectorXd& px : is.pixels)
        if (px.size() != 4) std::abort();
    });
  Try([&](uvs::StreamReadReport* r) {
    const uvs::PoseStream ps = uvs::ReadPoseLog(path, r);
    CheckStamps(ps.t, ps.position.size());
    if (ps.orientation.size() != ps.t.size()) std::abort();
    for (const Eigen::Quaterniond& q : ps.orientation)
      if (!(std::abs(q.norm() - 1.0) <= 1e-12)) std::abort();  // checked to 1e-6, then normalized
  });
  return 0;
}

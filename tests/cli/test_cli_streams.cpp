// `uvs identify --joints/--poses --pixels` end to end (issue 18): a two-stream log cut from a
// simulation (joints at every output row, images at every 4th with a point dropped now and
// then), ROS flavours, and bad logs exiting 2 with file, line and column.
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/features.hpp"
#include "io/csv_io.hpp"
#include "io/scenario_io.hpp"
#include "tests/common/files.hpp"
#include "tests/common/uvs_command.hpp"

namespace {

using uvs::CommandResult;
using uvs::Slurp;

CommandResult Uvs(const std::string& args) { return uvs::RunUvs(args); }

void WriteFile(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string Num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// joints.csv, joints_ros.csv (names reversed), pixels.csv, pixels_ros.csv from a thesis-sim2 run.
std::string MakeLogs() {
  static const std::string dir = [] {
    const std::string d = uvs::TempDir("uvs_cli_streams_");
    EXPECT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.duration=10 -o " + d + "/sim").code, 0);
    const uvs::CsvTable t = uvs::ReadCsvFile(d + "/sim/trajectory.csv");
    const int ct = t.Column("t");
    std::string joints = "t,q1,q2,q3\n", pixels = "t,u1,v1,u2,v2,u3,v3\n";
    std::string jros = "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.name0,field.name1,"
                       "field.name2,field.position0,field.position1,field.position2\n";
    std::string pros = "%time,field.header.stamp,u1,v1,u2,v2,u3,v3\n";
    std::string poses = "t,x,y,z,qx,qy,qz,qw\n", late = "t,u1,v1,u2,v2,u3,v3\n";
    const uvs::Scenario sc = uvs::LoadScenarioPreset("thesis-sim2");
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const auto& row = t.rows[r];
      const double tt = row[ct];
      const std::string ns = std::to_string(static_cast<long long>(std::llround(tt * 1e9)));
      const double tr = static_cast<double>(std::llround(tt * 1e9)) * 1e-9;  // the time the ROS files say
      std::string q;
      for (int i = 1; i <= 3; ++i) q += "," + Num(row[t.Column("q" + std::to_string(i))]);
      joints += Num(tr) + q + "\n";
      {  // the tool pose by the preset's own kinematics
        uvs::VectorNd qv(3);
        for (int i = 0; i < 3; ++i) qv(i) = row[t.Column("q" + std::to_string(i + 1))];
        uvs::RobotData<double> rd;
        uvs::ComputeKinematics(sc.robot, qv, &rd);
        const Eigen::Quaterniond o(rd.R_E);
        poses += Num(tr) + "," + Num(rd.p_E(0)) + "," + Num(rd.p_E(1)) + "," + Num(rd.p_E(2)) + "," + Num(o.x()) +
                 "," + Num(o.y()) + "," + Num(o.z()) + "," + Num(o.w()) + "\n";
      }
      jros += ns + "," + std::to_string(r) + "," + ns + ",,j3,j2,j1," + Num(row[t.Column("q3")]) + "," +
              Num(row[t.Column("q2")]) + "," + Num(row[t.Column("q1")]) + "\n";
      if (r % 4 != 2) continue;
      std::string px;
      for (int i = 1; i <= 3; ++i) {
        const bool drop = (r / 4) % 7 == static_cast<std::size_t>(i);  // some frames miss a point
        px += drop ? ",," : "," + Num(row[t.Column("u" + std::to_string(i))]) + "," + Num(row[t.Column("v" + std::to_string(i))]);
      }
      pixels += Num(tr) + px + "\n";
      late += Num(tr + 0.05) + px + "\n";  // stamped 50 ms after the pose it shows
      pros += ns + "," + ns + px + "\n";
    }
    WriteFile(d + "/joints.csv", joints);
    WriteFile(d + "/joints_ros.csv", jros);
    WriteFile(d + "/pixels.csv", pixels);
    WriteFile(d + "/pixels_ros.csv", pros);
    WriteFile(d + "/poses.csv", poses);
    WriteFile(d + "/pixels_late.csv", late);
    return d;
  }();
  return dir;
}

TEST(CliStreams, TwoStreamLogIdentifiesTheCameraAndWritesTheNewFields) {
  const std::string d = MakeLogs();
  const CommandResult r = Uvs("identify --joints " + d + "/joints.csv --pixels " + d +
                              "/pixels.csv --preset thesis-sim2 -o " + d + "/id");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(Slurp(d + "/id/identification.json"));
  for (const char* key : {"latency_s", "latency_std_s", "images_used", "observations_used", "skipped",
                          "detections_missing", "files", "rms_at_zero_px"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["latency_s"], 0.0);
  EXPECT_TRUE(j["latency_std_s"].is_null());
  EXPECT_GT(j["detections_missing"].get<int>(), 0);
  EXPECT_EQ(j["observations_used"].get<int>(), 3 * j["images_used"].get<int>() - j["detections_missing"].get<int>());
  // thesis-sim2's camera: au = 800; a noise-free log paired at its own stamps (the simulator's
  // output rows) is exact up to the interpolation, which is not used here (images on joint rows).
  EXPECT_NEAR(j["camera"]["intrinsics"]["au"].get<double>(), 800.0, 1e-6 * 800);
  EXPECT_EQ(Slurp(d + "/id/residuals.csv").rfind("sample,t,point,", 0), 0u);
  EXPECT_NE(r.out.find("images"), std::string::npos) << r.out;
}

TEST(CliStreams, RosExportsReadToTheSameCamera) {
  const std::string d = MakeLogs();
  const CommandResult plain = Uvs("identify --joints " + d + "/joints.csv --pixels " + d +
                                  "/pixels.csv --preset thesis-sim2 -o " + d + "/id_plain");
  ASSERT_EQ(plain.code, 0) << plain.err;
  const CommandResult ros = Uvs("identify --joints " + d + "/joints_ros.csv --pixels " + d +
                                "/pixels_ros.csv --joint-names j1,j2,j3 --preset thesis-sim2 -o " + d + "/id_ros");
  ASSERT_EQ(ros.code, 0) << ros.err;
  EXPECT_NE(ros.err.find("ROS joint_states (time from field.header.stamp)"), std::string::npos) << ros.err;
  const nlohmann::json a = nlohmann::json::parse(Slurp(d + "/id_plain/identification.json"));
  const nlohmann::json b = nlohmann::json::parse(Slurp(d + "/id_ros/identification.json"));
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(a["theta"][k].get<double>(), b["theta"][k].get<double>(), 1e-9) << k;
  // Without the names the file's order (j3, j2, j1) is taken, with a warning: a wrong camera.
  const CommandResult unnamed = Uvs("identify --joints " + d + "/joints_ros.csv --pixels " + d +
                                    "/pixels_ros.csv --preset thesis-sim2 -o " + d + "/id_unnamed");
  EXPECT_NE(unnamed.err.find("--joint-names"), std::string::npos) << unnamed.err;
  const CommandResult missing = Uvs("identify --joints " + d + "/joints_ros.csv --pixels " + d +
                                    "/pixels_ros.csv --joint-names j1,j2,j4 --preset thesis-sim2 -o " + d + "/id_x");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("joints_ros.csv:2: key 'field.name*'"), std::string::npos) << missing.err;
}

TEST(CliStreams, PosesAndAnEstimatedLatency) {
  const std::string d = MakeLogs();
  const CommandResult j = Uvs("identify --joints " + d + "/joints.csv --pixels " + d +
                              "/pixels.csv --preset thesis-sim2 -o " + d + "/id_j");
  const CommandResult p = Uvs("identify --poses " + d + "/poses.csv --pixels " + d +
                              "/pixels.csv --preset thesis-sim2 -o " + d + "/id_p");
  ASSERT_EQ(j.code, 0) << j.err;
  ASSERT_EQ(p.code, 0) << p.err;
  const nlohmann::json a = nlohmann::json::parse(Slurp(d + "/id_j/identification.json"));
  const nlohmann::json b = nlohmann::json::parse(Slurp(d + "/id_p/identification.json"));
  EXPECT_EQ(b["files"]["poses"]["time_column"], "t");
  // Images on pose rows, noise-free: the same camera (quaternions written to 17 digits).
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(a["theta"][k].get<double>(), b["theta"][k].get<double>(), 1e-9) << k;
  // Images stamped 50 ms late: --latency auto finds it (images on joint rows at that latency).
  const CommandResult l = Uvs("identify --joints " + d + "/joints.csv --pixels " + d +
                              "/pixels_late.csv --latency auto --preset thesis-sim2 -o " + d + "/id_l");
  ASSERT_EQ(l.code, 0) << l.err;
  const nlohmann::json c = nlohmann::json::parse(Slurp(d + "/id_l/identification.json"));
  ASSERT_FALSE(c["latency_s"].is_null()) << c["warnings"];
  EXPECT_NEAR(c["latency_s"].get<double>(), 0.05, 1e-4);
  EXPECT_FALSE(c["latency_std_s"].is_null());
  EXPECT_GT(c["rms_at_zero_px"].get<double>(), 100.0 * c["rms_at_latency_px"].get<double>());
  EXPECT_NE(l.out.find("latency 50"), std::string::npos) << l.out;
}

TEST(CliStreams, BadLogsExitTwoWithFileLineAndColumn) {
  const std::string d = MakeLogs();
  WriteFile(d + "/late.csv", "t,u1,v1,u2,v2,u3,v3\n100,1,2,3,4,5,6\n101,1,2,3,4,5,6\n");
  const CommandResult late = Uvs("identify --joints " + d + "/joints.csv --pixels " + d +
                                 "/late.csv --preset thesis-sim2 -o " + d + "/id_late");
  EXPECT_EQ(late.code, 2);
  EXPECT_NE(late.err.find("late.csv:2: key 't'"), std::string::npos) << late.err;
  WriteFile(d + "/half.csv", "t,u1,v1,u2,v2,u3,v3\n0,1,2,3,4,5,6\n0.5,1,,3,4,5,6\n");
  const CommandResult half = Uvs("identify --joints " + d + "/joints.csv --pixels " + d +
                                 "/half.csv --preset thesis-sim2 -o " + d + "/id_half");
  EXPECT_EQ(half.code, 2);
  EXPECT_NE(half.err.find("half.csv:3: key 'v1'"), std::string::npos) << half.err;
  WriteFile(d + "/back.csv", "t,q1,q2,q3\n0,1,2,3\n0.2,1,2,3\n0.1,1,2,3\n");
  const CommandResult back = Uvs("identify --joints " + d + "/back.csv --pixels " + d +
                                 "/pixels.csv --preset thesis-sim2 -o " + d + "/id_back");
  EXPECT_EQ(back.code, 2);
  EXPECT_NE(back.err.find("back.csv:4: key 't'"), std::string::npos) << back.err;
  WriteFile(d + "/poses.csv", "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n0.1,0,0,0,0.1,0,0,1\n");
  const CommandResult quat = Uvs("identify --poses " + d + "/poses.csv --pixels " + d +
                                 "/pixels.csv --preset thesis-sim2 -o " + d + "/id_quat");
  EXPECT_EQ(quat.code, 2);
  EXPECT_NE(quat.err.find("poses.csv:3: key 'qx,qy,qz,qw'"), std::string::npos) << quat.err;
  EXPECT_EQ(Uvs("identify --joints " + d + "/joints.csv --preset thesis-sim2 -o " + d + "/id_nopix").code, 2);
  EXPECT_EQ(Uvs("identify --joints " + d + "/joints.csv --pixels " + d + "/pixels.csv --latency soon "
                "--preset thesis-sim2 -o " + d + "/id_lat").code, 2);
  // The one-table form's row options are refused, not ignored.
  const CommandResult every = Uvs("identify --joints " + d + "/joints.csv --pixels " + d + "/pixels.csv --every 2 "
                                  "--preset thesis-sim2 -o " + d + "/id_every");
  EXPECT_EQ(every.code, 2);
  EXPECT_NE(every.err.find("key '--every'"), std::string::npos) << every.err;
  for (const char* out : {"/id_late", "/id_half", "/id_back", "/id_quat", "/id_nopix", "/id_lat", "/id_every"})
    EXPECT_FALSE(std::ifstream(d + out + "/identification.json").good()) << out;
}

}  // namespace

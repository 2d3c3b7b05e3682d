// The --set route of uvs campaign and the struct route of uvs tune draw the same estimates
// (one implementation of the --perturb-* shortcuts, issue 17).
#include <gtest/gtest.h>

#include "campaigns/campaign.hpp"
#include "io/campaign_io.hpp"
#include "io/scenario_io.hpp"

namespace uvs {
namespace {

TEST(CampaignPlan, TuneAndCampaignPerturbTheEstimateAlike) {
  const Scenario s = LoadScenarioPreset("thesis-sim2");
  CampaignOptions o;
  o.runs = 5;
  o.seed = 9;
  o.perturb_intrinsics_pct = 20;
  o.perturb_rotation_deg = 15;
  o.perturb_translation_m = 0.02;
  const CampaignPlan plan = MakeCampaignPlan(ScenarioToToml(s), o);
  for (long run = 0; run < o.runs; ++run) {
    const Scenario a = plan.ScenarioOf(run);
    const Scenario b = PerturbEstimate(s, o.Specs(), o.seed, run);
    // Bit for bit: the TOML text carries 17 digits, the arithmetic is the same.
    EXPECT_EQ(a.estimate.K.au, b.estimate.K.au) << run;
    EXPECT_EQ(a.estimate.K.v0, b.estimate.K.v0) << run;
    EXPECT_EQ(a.estimate.R, b.estimate.R) << run;
    EXPECT_EQ(a.estimate.t, b.estimate.t) << run;
    EXPECT_NE(a.estimate.K.au, s.estimate.K.au) << run;
    const auto [intrinsics, angle] = EstimateError(a);
    EXPECT_GE(intrinsics, 0.0);
    EXPECT_GE(angle, 0.0);
  }
}

}  // namespace
}  // namespace uvs

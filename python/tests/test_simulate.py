"""uvs.simulate against the CLI: the same numbers to the last digit written; summary, history;
threads; the progress callback; the trajectory as numpy columns."""

import os
import sys
import threading
import time
import unittest

import numpy as np

import uvs
from _common import TableAssertions, read_json, run_cli, scratch, without


class SimulateEqualsCli(TableAssertions):
    def test_each_preset_as_shipped_equals_the_cli_to_the_last_digit(self):
        names = [name for name, _ in uvs.presets()]
        self.assertEqual(len(names), 4)
        for name in names:
            with self.subTest(preset=name):
                out = scratch(f"cli-{name}")
                rc, _, err = run_cli("simulate", "--preset", name, "-o", out)
                self.assertIn(rc, (0, 3), err)
                r = uvs.simulate(uvs.preset(name))
                self.assertColumnsAsWritten(r.trajectory, os.path.join(out, "trajectory.csv"))
                self.assertColumnsAsWritten(r.history, os.path.join(out, "history.csv"))
                # summary.json's keys and values; wall time is the one thing that differs.
                self.assertEqual(without(r.summary, {"wall_time_s"}),
                                 without(read_json(os.path.join(out, "summary.json")), {"wall_time_s"}))

    def test_set_overrides_and_a_recorded_history_equal_the_cli(self):
        sets = {"sim.duration": 3.0, "adaptation.history": "recorded", "adaptation.record_max": 5}
        out = scratch("cli-recorded")
        args = [a for k, v in sets.items() for a in ("--set", f"{k}={uvs.toml_value(v)}")]
        rc, _, err = run_cli("simulate", "--preset", "thesis-sim2", *args, "-o", out)
        self.assertEqual(rc, 0, err)
        r = uvs.simulate(uvs.preset("thesis-sim2").with_(**sets))
        self.assertGreater(len(r.history["t"]), 5)  # samples replaced: removed_at set
        self.assertTrue(np.isfinite(r.history["removed_at"]).any())
        self.assertColumnsAsWritten(r.trajectory, os.path.join(out, "trajectory.csv"))
        self.assertColumnsAsWritten(r.history, os.path.join(out, "history.csv"))

    def test_write_gives_the_cli_folder(self):
        s = uvs.preset("thesis-sim1", **{"sim.duration": 1.0})
        out = scratch("written")
        uvs.simulate(s).write(out)
        self.assertEqual(sorted(os.listdir(out)),
                         sorted([".uvs-output", "trajectory.csv", "history.csv", "summary.json", "scenario.toml"]))


class SimulateFromPython(unittest.TestCase):
    def setUp(self):
        self.s = uvs.preset("thesis-sim2", **{"sim.duration": 4.0})

    def test_trajectory_columns_are_float64_views_of_one_block(self):
        t = uvs.simulate(self.s).trajectory
        self.assertEqual(len(t["t"]), 401)
        base = t["t"].base
        for name, col in t.items():
            self.assertEqual((col.dtype, col.ndim), (np.float64, 1), name)
            self.assertTrue(col.flags.c_contiguous, name)
            self.assertIs(col.base, base, name)  # single copy: no per-column allocation
        self.assertEqual(t["t"][-1], 4.0)

    def test_two_threads_at_once_equal_two_runs_one_after_the_other(self):
        scenarios = [self.s, self.s.with_(**{"gains.Kp": 5e-5})]
        sequential = [uvs.simulate(s).trajectory for s in scenarios]
        parallel = [None, None]

        def run(i):
            parallel[i] = uvs.simulate(scenarios[i]).trajectory

        threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        for a, b in zip(sequential, parallel):
            self.assertEqual(list(a), list(b))
            for k in a:
                np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        self.assertFalse(np.array_equal(sequential[0]["q1"], sequential[1]["q1"]))

    def test_the_gil_is_released_while_cvodes_runs(self):
        # A Python thread spins while uvs.simulate runs in this one: with the GIL released it
        # counts all along the run; held, it could count only in switch slices (0.1 ms here) at
        # the progress callbacks. The count from the first callback (inside the C++ call) to the
        # return is compared with what one slice per callback could give. The comparison needs a
        # run long enough to tell (0.1 s); how long a simulated second takes depends on the
        # integrator and the machine, so the simulated duration doubles until the run is long
        # enough (a time measured, never a time required).
        for duration in (10.0, 20.0, 40.0, 80.0, 160.0, 320.0):
            c1, first, wall, calls = self._spin_during_a_run(duration)
            if wall > 0.1:
                break
        self.assertGreater(wall, 0.1, "even 320 simulated seconds ran in under 0.1 s")
        per_slice = 1e-4 * 3e7         # a slice of a fast loop: 3e7 increments/s at most
        self.assertGreater(c1 - first, 20 * per_slice * calls)

    def _spin_during_a_run(self, duration):
        s = uvs.preset("thesis-experiment", **{"sim.duration": duration})
        count, marks, done = [0], [], threading.Event()

        def spin():
            while not done.is_set():
                count[0] += 1
        old = sys.getswitchinterval()
        sys.setswitchinterval(1e-4)
        th = threading.Thread(target=spin)
        th.start()
        try:
            t0 = time.perf_counter()
            uvs.simulate(s, progress=lambda t, wall: marks.append(count[0]), progress_interval_s=0.05)
            c1, wall = count[0], time.perf_counter() - t0
        finally:
            done.set()
            th.join()
            sys.setswitchinterval(old)
        return c1, marks[0], wall, len(marks)

    def test_progress_is_called_with_the_gil_and_its_exception_raised_after_the_run(self):
        calls = []
        uvs.simulate(self.s, progress=lambda t, wall: calls.append((t, wall)), progress_interval_s=0.0)
        self.assertGreater(len(calls), 1)
        self.assertTrue(all(0.0 <= t <= 4.0 for t, _ in calls))

        seen = []

        def bad(t, wall):
            seen.append(t)
            raise KeyError("from the callback")
        with self.assertRaises(KeyError):
            uvs.simulate(self.s, progress=bad, progress_interval_s=0.0)
        self.assertEqual(len(seen), 1)  # not called again after it raised

    def test_options_mirror_the_cpp_defaults(self):
        o = uvs.SimulationOptions()
        self.assertEqual((o.jacobian, o.max_steps, o.max_output_rows, o.step_budget, o.max_wall_time, o.min_depth),
                         ("autodiff", 5_000_000, 1_000_000, 0, 0.0, 1e-3))
        fd = uvs.simulate(self.s, jacobian="fd")
        ad = uvs.simulate(self.s)
        self.assertNotEqual(fd.summary["solver"], ad.summary["solver"])
        self.assertAlmostEqual(fd.summary["final_error_px"], ad.summary["final_error_px"], delta=1e-3)

    def test_integrator_split_where_the_torque_is_held_and_input_error_elsewhere(self):
        self.assertEqual(uvs.SimulationOptions().integrator, "auto")
        held = uvs.preset("thesis-experiment").with_(**{"sim.duration": 0.5})
        self.assertEqual(uvs.simulate(held).summary["solver"]["integrator"], "split")
        self.assertEqual(uvs.simulate(held, integrator="rk").summary["solver"]["integrator"], "rk")
        with self.assertRaises(uvs.InputError) as e:
            uvs.simulate(self.s, integrator="split")  # continuous
        self.assertIn("joint_period", str(e.exception))
        with self.assertRaises(uvs.InputError):
            uvs.simulate(held, integrator="euler")

    def test_a_run_that_stops_is_a_status(self):
        r = uvs.simulate(self.s, step_budget=10)
        self.assertEqual(r.status, "budget_exceeded")
        self.assertEqual(r.summary["status"], "budget_exceeded")

    def test_verify_a_result_and_a_scenario(self):
        r = uvs.simulate(self.s)
        v = uvs.verify(r, certificate=False)
        self.assertTrue(v.passed, v.brief_report())
        self.assertIs(v.simulation, r)
        self.assertEqual({c["name"] for c in v.checks} >= {"lyapunov_identity", "rank_Y"}, True)
        self.assertIn("t", v.timeseries)
        v2 = uvs.verify(self.s, certificate=False, simulation={"max_output_rows": 10_000})
        self.assertEqual(v2.report["checks"], v.report["checks"])


if __name__ == "__main__":
    unittest.main()

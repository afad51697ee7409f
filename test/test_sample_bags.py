"""The sample bags in bags/ are readable rosbag2 bags and current with the solver's output.

They are made by `make bags` (the node demo with `publish.every=10`). Each bag is read with
the independent `rosbags` reader; its impact summary gives the eps, U, V the node detected,
and a fresh `solve()` with the same inputs must reproduce the recorded wrench series. After a
solver change this test fails until `make bags` is run and the bags are committed.
"""

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

from plate_impact_ros import parameters
from plate_impact_ros.demo import FREE_SURFACE_INTERVAL
from plate_impact_ros.slamming_node import free_surface_times
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings

BAGS = Path(__file__).resolve().parent.parent / 'bags'
EVERY = 10   # publish.every used by `make bags`


def _read(bag):
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=typestore) as reader:
        def topic(name):
            connections = [c for c in reader.connections if c.topic == name]
            return [reader.deserialize(raw, c.msgtype)
                    for c, _t, raw in reader.messages(connections)]
        summary = topic('/slamming/impact_summary')
        wrenches = topic('/slamming/wrench')
    assert len(summary) == 1
    values = {kv.key: kv.value for kv in summary[0].status[0].values}
    return values, wrenches


@pytest.mark.parametrize('name, ventilation', [('steel_plate_ventilated', True),
                                               ('steel_plate_non_ventilated', False)])
def test_sample_bag_matches_a_fresh_solve(name, ventilation):
    values, wrenches = _read(BAGS / name)
    config = parameters.read_parameters_file(BAGS.parent / 'config' / 'steel_plate.yaml')
    config.update({'solver.ventilation': ventilation,
                   'impact.angle_deg': float(values['eps_deg']),
                   'impact.horizontal_speed': float(values['U']),
                   'impact.vertical_speed': float(values['V'])})
    impact = parameters.resolve(config)
    settings = SolverSettings.from_parameters(impact)
    solution = solve(ImpactProblem.from_parameters(impact), settings,
                     free_surface_times=free_surface_times(FREE_SURFACE_INTERVAL,
                                                           settings.t_end))
    assert int(values['samples']) == solution.t.size
    indices = list(range(0, solution.t.size, EVERY))
    if indices[-1] != solution.t.size - 1:
        indices.append(solution.t.size - 1)
    assert len(wrenches) == len(indices)
    recorded = np.array([w.wrench.force.z for w in wrenches])
    # span 1 m (config default); the summary's inputs carry 9 significant digits, so the
    # fresh solve can differ from the recorded one by input rounding only: rtol 1e-6.
    np.testing.assert_allclose(recorded, solution.force_per_span[indices], rtol=1e-6,
                               atol=1e-6 * np.abs(solution.force_per_span).max())
    stamps = np.array([w.header.stamp.sec + 1e-9 * w.header.stamp.nanosec for w in wrenches])
    # stamps are impact start + t L/U, to the nanosecond (float seconds: ~1e-7 s resolution)
    np.testing.assert_allclose(stamps - stamps[0], solution.physical_time[indices]
                               - solution.physical_time[0], atol=1e-6)
    assert values['stop_reason'] == solution.stop_reason

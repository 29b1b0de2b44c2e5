"""A run's labels against the parameters its nodes logged (core)."""

from quadsil.scenario import labels


def write_logs(folder, **lines):
    folder.mkdir()
    for node, params in lines.items():
        (folder / f"{node}.log").write_text(f"network: ROS_DOMAIN_ID=3\nparameters: {params}\n")


def test_labels_are_read_from_each_node_s_parameter_line(tmp_path):
    write_logs(tmp_path / "logs",
               noise_injector="clock_mode='lockstep' color='white' power=[0.01, 1e-06] seed=7",
               quad_plant="clock_mode='stepped' duration=6.0 mass=0.65",
               controller="law='pid' pid.kp=[1.0, 2.0]")
    assert labels.loaded(tmp_path / "logs") == {"noise": "white", "seed": 7, "duration_s": 6.0,
                                                "clock_mode": "stepped", "controller": "pid"}


def test_a_label_that_is_not_what_a_node_ran_is_named():
    manifest = {"noise": "brown", "seed": 0, "controller": "backstepping"}
    assert labels.mismatch(manifest, {"noise": "brown", "seed": 0}) == ""
    assert labels.mismatch(manifest, {"noise": "white"}) == (
        "the manifest's noise is 'brown', but noise_injector ran with color='white'")
    assert "controller ran with law='pid'" in labels.mismatch(manifest, {"controller": "pid"})


def test_a_node_without_the_parameter_or_its_log_says_nothing(tmp_path):
    write_logs(tmp_path / "logs", controller="betaflight.angle_limit=60.0 mass=0.65")
    assert labels.loaded(tmp_path / "logs") == {}

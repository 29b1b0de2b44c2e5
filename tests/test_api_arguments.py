"""The Python API's arguments of the wrong kind: one ValueError line in the API's terms,
before anything starts (core). Each gave a raw TypeError or AttributeError, or a message
about a command-line flag (params="..." said "--param 'q'")."""

import pytest

import quadsil
from quadsil.api import ArgumentError

RUN_CASES = [
    ((None, "pid"), {}, "noise: expected a noise name"),
    (("brown", 42), {}, "controller: expected a controller name"),
    (("brown", "pid"), {"params": [1, 2]}, "params: expected {'NODE:NAME': value}"),
    (("brown", "pid"), {"params": "quad_plant:mass=0.7"}, "got 'quad_plant:mass=0.7' (str)"),
    (("brown", "pid"), {"out": 123}, "out: expected a folder path"),
    (("brown", "pid"), {"out": b"runs/x"}, "(bytes)"),
    (("brown", "pid"), {"tags": ["a"]}, "tags: expected a dict"),
    (("brown", "pid"), {"wait": "x"}, "wait: expected seconds"),
    (("brown", "pid"), {"progress": "x"}, "progress: expected a function"),
    (("brown", "pid"), {"scenario_files": "x.yaml"}, "scenario_files: expected a list"),
    (("brown", "pid"), {"domain_id": "5"}, "domain_id: expected an integer, got '5'"),
    (("brown", "pid"), {"seed": True}, "seed: expected an integer"),
    (("brown", "pid"), {"check": "yes"}, "check: expected True or False, got 'yes'"),  # issue 42
]


@pytest.mark.parametrize("args, kwargs, says", RUN_CASES)
def test_run_names_the_argument_what_it_takes_and_what_it_got(tmp_path, monkeypatch,
                                                               args, kwargs, says):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ArgumentError) as err:
        quadsil.run(*args, **kwargs)
    assert says in str(err.value) and "--" not in str(err.value).split(",")[0]
    assert isinstance(err.value, ValueError) and not list(tmp_path.iterdir())


VALUE_CASES = [  # each named a command-line flag, or an invented value (issue 25)
    ({"params": {"mass": 1.0}}, "params key 'mass': expected NODE:NAME"),
    ({"params": ["q"]}, "params entry 'q': expected NODE:NAME=VALUE"),
    ({"domain_id": 500}, "domain_id=500: expected"),
    ({"wait": -1}, "wait=-1: expected a number > 0"),
    ({"tags": {"a": float("nan")}}, "tags: a=nan: expected KEY=VALUE"),
    ({"real_time_factor": 2.0}, "real_time_factor=2: only with clock=wallclock"),
    # accepted before (issue 42): a wait of 1e308 s, a 120,000-character tag, and a
    # folder name with a newline or a tab (every line that names it broke)
    ({"wait": 1e308}, "wait=1e+308: expected a number > 0 and at most 86400 s (a day)"),
    ({"tags": {"note": "x" * 120_000}}, "a text of 120000 characters; a tag holds at most 1000"),
    ({"out": "runs/a\nb"}, "a control character ('\\n') in its name"),
    ({"out": "runs/a\tb"}, "a control character ('\\t') in its name"),
]


@pytest.mark.parametrize("kwargs, says", VALUE_CASES)
def test_a_bad_value_is_named_in_the_apis_terms(tmp_path, monkeypatch, kwargs, says):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError) as err:
        quadsil.run("brown", "pid", **kwargs)
    assert says in str(err.value) and "--" not in str(err.value), str(err.value)
    assert not list(tmp_path.iterdir())


def test_an_existing_out_is_named_as_the_argument(tmp_path):
    with pytest.raises(ValueError, match="choose another out=$"):
        quadsil.run("brown", "pid", out=tmp_path)


@pytest.mark.parametrize("call, says", [
    (lambda: quadsil.load(None), "run_dir: expected a run folder path"),
    (lambda: quadsil.load(123), "got 123 (int)"),
    (lambda: quadsil.campaign(123), "spec: expected a spec file path or a dict"),
    (lambda: quadsil.campaign({"seeds": 1}, jobs="2"), "jobs: expected an integer"),
    (lambda: quadsil.campaign({"seeds": 1}, scheduler="tcp://127.0.0.1:1", scheduler_timeout="9"),
     "scheduler_timeout: expected a number of seconds, got '9' (str)"),
])
def test_load_and_campaign_name_the_argument(call, says):
    with pytest.raises(ArgumentError, match=None) as err:
        call()
    assert says in str(err.value)


def test_an_unknown_axis_names_the_valid_ones():
    import numpy as np

    from run_analysis.reader import RunData

    fields = RunData.__dataclass_fields__
    data = RunData(**{name: np.zeros((2, 4)) for name in fields if name != "manifest"},
                   **({"manifest": {}} if "manifest" in fields else {}))
    with pytest.raises(ValueError, match="axis 'z': expected one of roll, pitch, yaw, altitude"):
        data.axis("z")


@pytest.mark.parametrize("via_symlink", [False, True])
def test_a_campaign_into_a_folder_no_campaign_made_is_refused(tmp_path, via_symlink):
    """run_campaign.py --out pointing at a folder of other things (or a symlink to one)
    wrote runs/ and report/ into it and exited 0 (issue 42)."""
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("mine")
    out = home
    if via_symlink:
        out = tmp_path / "link"
        out.symlink_to(home)
    spec = {"controllers": ["pid"], "noises": ["white"], "scales": [1.0],
            "injections": ["actuator"], "seeds": 1, "duration": 1.0}
    with pytest.raises(ValueError, match=r"a folder no campaign made \(it holds thesis.tex\)"):
        quadsil.campaign(spec, out=out, jobs=1)
    assert sorted(p.name for p in home.iterdir()) == ["thesis.tex"]

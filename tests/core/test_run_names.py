"""MLflow run names: short and readable, the energy preset and depth first."""

from furniseg.app.tracking import run_name


def test_the_main_job_is_named_by_its_preset_and_depth():
    assert run_name(["+energy=full", "depth=on"], True) == "full rgbd"
    assert run_name(["+energy=cover"], False) == "cover rgb"


def test_other_overrides_follow_with_paths_cut_and_the_whole_name_capped():
    name = run_name(["+energy=full", "data=coco", "data.root=/a/b/kitchens", "n_jobs=1"], True)
    assert name == "full rgbd data=coco data.root=kitchens n_jobs=1"
    long = run_name(["+energy=full", *[f"objectness.p{i}=0.123456" for i in range(20)]], True)
    assert len(long) == 60 and long.endswith("…") and long.startswith("full rgbd objectness.p0=")
    assert run_name(["hydra.run.dir=x"]) == "default"

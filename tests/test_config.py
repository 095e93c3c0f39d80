import pytest

from kitchenact_cli.cli.config_cmd import config_yaml
from kitchenact_cli.config import AnalysisConfig, FunctionalConfig, from_mapping, load_config
from kitchenact_cli.errors import ConfigError


def test_a_list_of_candidates_is_read_checked_and_kept_as_a_tuple() -> None:
    config = from_mapping(AnalysisConfig, {"functional": {"svm_c_grid": [1, 10.5]}})
    assert config.functional.svm_c_grid == (1.0, 10.5)
    with pytest.raises(ConfigError, match=r"functional.kernel_weights\[1\]: 1.5 is out of range"):
        from_mapping(AnalysisConfig, {"functional": {"kernel_weights": [0.5, 1.5]}})
    with pytest.raises(ConfigError, match="functional.svm_c_grid: expected a list of numbers"):
        from_mapping(AnalysisConfig, {"functional": {"svm_c_grid": 10}})
    with pytest.raises(ConfigError, match="expected a list of numbers"):
        from_mapping(AnalysisConfig, {"functional": {"svm_c_grid": []}})


def test_the_settings_file_config_show_writes_reads_back_unchanged(tmp_path) -> None:
    changed = from_mapping(AnalysisConfig, {
        "functional": {"kernel_weights": [0.0, 1.0]}, "segment": {"dim_ratio": 0.9},
        "calibration": {"outlier_factor": 4.0}, "evaluation": {"match_mm": 50.0},
    })
    path = tmp_path / "config.yaml"
    path.write_text(config_yaml(changed))
    assert load_config(path) == changed
    assert FunctionalConfig().kernel_weights == (0.0, 0.25, 0.5, 0.75, 1.0)

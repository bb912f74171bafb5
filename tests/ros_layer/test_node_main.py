"""Which executor a node spins in: its own default, unless ICUB_ROS_EXECUTOR names one."""
import pytest

from icub_ros.node_main import EXECUTOR_VARIABLE, StartupError, executor_kind


def test_a_node_spins_in_its_own_default_unless_the_variable_names_one(monkeypatch):
    monkeypatch.delenv(EXECUTOR_VARIABLE, raising=False)
    assert executor_kind() == 'single'  # the graph's nodes
    assert executor_kind('events') == 'events'  # the viewer's
    monkeypatch.setenv(EXECUTOR_VARIABLE, 'single')
    assert executor_kind('events') == 'single'
    monkeypatch.setenv(EXECUTOR_VARIABLE, '')  # set but empty: the default
    assert executor_kind('events') == 'events'


def test_an_unknown_executor_is_one_clear_error(monkeypatch):
    monkeypatch.setenv(EXECUTOR_VARIABLE, 'threads')
    with pytest.raises(StartupError, match=r"ICUB_ROS_EXECUTOR='threads': use one of events, single"):
        executor_kind()

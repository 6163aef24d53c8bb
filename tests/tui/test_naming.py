"""The Calibrate screen's naming model: one id per ball; unname what is under the cursor; a name stays put."""
import numpy as np

from labrig.tui.naming import MarkerNames, reach

DETS = np.array([[100.0, 50.0], [200.0, 80.0], [300.0, 20.0]])


def test_a_click_on_a_ball_names_its_detected_centre_and_moves_on_to_the_next_free_id():
    names = MarkerNames(2, 5)
    nxt = names.name(0, 0, 101.5, 49.0, DETS, radius=4.0)
    assert tuple(names.seeds[0, 0]) == (100.0, 50.0) and nxt == 1
    assert names.count(0) == 1 and names.count(1) == 0


def test_a_click_away_from_any_detected_ball_is_kept_where_it_was_put():
    names = MarkerNames(1, 5)
    names.name(0, 2, 150.0, 60.0, DETS, radius=4.0)
    assert tuple(names.seeds[0, 2]) == (150.0, 60.0)


def test_one_id_per_ball_naming_a_named_ball_again_moves_its_id():
    names = MarkerNames(1, 5)
    names.name(0, 0, 100.0, 50.0, DETS, radius=4.0)
    nxt = names.name(0, 3, 100.5, 50.5, DETS, radius=4.0)
    assert np.isnan(names.seeds[0, 0, 0]) and tuple(names.seeds[0, 3]) == (100.0, 50.0)
    assert nxt == 4 and names.count(0) == 1


def test_the_next_id_wraps_to_the_first_free_one():
    names = MarkerNames(1, 3)
    names.name(0, 1, 200.0, 80.0, DETS, radius=4.0)
    assert names.name(0, 2, 300.0, 20.0, DETS, radius=4.0) == 0


def test_unname_takes_the_ball_under_the_cursor_else_the_current_id():
    names = MarkerNames(1, 5)
    names.name(0, 1, 100.0, 50.0, DETS, radius=4.0)
    names.name(0, 4, 200.0, 80.0, DETS, radius=4.0)
    assert names.unname(0, 0, (199.0, 81.0), radius=4.0) == 4 and np.isnan(names.seeds[0, 4, 0])
    assert names.unname(0, 1, (10.0, 10.0), radius=4.0) == 1 and names.count(0) == 0


def test_reach_grows_when_zoomed_out():
    assert reach(1.0) == 4.0 and reach(0.1) == 15.0

"""Issue 15, small balls: a tie in the seeds' size vote goes to the better-supported outlines.

Tuning scene 3 resized to 6 px balls, camera 0, seeds drawn as the tuning evaluation draws them: two
seeds offer only the ball (0.85 and 0.93 of its size, strong outlines), two offer an outline 1.45x the
ball, 2 px off it (the ball with its stud, a third of the support). Largest-wins put every ball's
search at 1.44x its size (labrig.calibrate.seeds.seed_diameter). The tie arises since each offer's
refinement keeps an outline of its start size (labrig.calibrate.ball_finder.SIZED); main, without that,
had no tie here."""

from labrig.calibrate.apparent import px_per_mm
from labrig.calibrate.ball_finder import as_float_rgb
from labrig.calibrate.finding import _camera
from labrig.calibrate.seeds import seed_diameter

from .scenes import benchmark_seeds, resized


def test_a_tied_size_vote_goes_to_the_ball_not_the_ball_with_its_stud():
    sc = resized(3, 6.0)
    t, seeds = benchmark_seeds(sc, 0, [3, 6])
    obj = sc.object_points
    scale = px_per_mm(_camera(obj, seeds, (sc.width, sc.height)), obj)
    d = seed_diameter(as_float_rgb(sc.render(0)), seeds, scale)
    assert abs(d / sc.ball_diameter - 1) < 0.15, d / sc.ball_diameter

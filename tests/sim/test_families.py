"""Every gait a held-out family uses has a tuning family too (issue 12: no parameter is chosen on a held-out
family, so a gait seen only there would never be tuned for)."""
from labrig.sim.family import FAMILIES, HELD_OUT, TUNING, draw_scene


def test_each_held_out_gait_has_a_tuning_family_with_other_fur_and_belt():
    for name in HELD_OUT:
        held = FAMILIES[name]
        tuned = [FAMILIES[t] for t in TUNING if FAMILIES[t].gait == held.gait]
        assert tuned, f"no tuning family gallops/walks/trots like {name}"
        if held.gait == "gallop":
            assert all(set(t.coats).isdisjoint(held.coats) and set(t.belts).isdisjoint(held.belts) for t in tuned)
    s = draw_scene("brown-grey-gallop", 1)
    assert s.gait == "gallop" and 500.0 <= s.speed_mm_s[0] <= s.speed_mm_s[1] <= 700.0

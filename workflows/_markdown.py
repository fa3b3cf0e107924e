"""The text of ``report.md``, from the dict written to ``report.json``."""

from __future__ import annotations


def completeness_lines(c) -> list:
    """The completeness section of ``report.md`` (an explored store)."""
    lines = ["", "## Completeness (exploration)", "",
             f"- walk {'closed (every edge traced)' if c['walk_closed'] else 'NOT closed'}: "
             f"{c['vertices']} vertices ({c['ms_vertices']} MS, {c['marginal_vertices']} marginal), "
             f"{c['edges']} edges, {c['degenerate_traces']} degenerate and {c['failed_traces']} "
             f"failed traces, {c['explore_seconds']:.0f} s; a degenerate end (more than 2N "
             f"constraints closing at once) is not walked on, only carried to the soft scene, and a "
             f"failed trace leaves its edge unknown, so closure is complete only up to those",
             f"- states: {c['states']}; explored {c['explored']}, sampled {c['sampled']}, "
             f"explored only {c['explored_only']}",
             "- saddle search " + ("closed (every state searched from)" if c["saddle_closed"]
                                   else "NOT closed") + f": {c['saddles_found']} index-1 saddles "
             + (f"found, {c['saddles']} transitions joining {c['saddle_transitions']} pairs of "
                f"states; the transition graph (moves and saddles) has "
                f"{c['transition_components']} connected components" if c["saddles"] is not None
                else "found, not stored (a store of format /3)"),
             "- states reached, by source: " + ", ".join(
                 f"{name.replace('_', ' ')} {count}" for name, count in c["sources"].items()),
             "- the completeness claim rests on the walk's closure, the carry of every vertex and "
             "the saddle search's closure; the escape moves are a heuristic beside them: "
             + (f"**{len(c['escape_only'])} states only they found** ({c['escape_only'][:20]})"
                if c["escape_only"] else "they found no state the others missed")]
    if c["trials"]:
        lines.append(f"- each state never sampled has probability below "
                     f"{c['never_sampled_probability_below_95']:.3g} at 95 % ({c['trials']} trials)")
    if c["sampled_only"]:
        lines.append(f"- **{len(c['sampled_only'])} states were sampled but not explored** (states "
                     f"{c['sampled_only'][:20]}, {c['trials_outside_explored']} trials): the walk is "
                     f"incomplete; `mspackings explore` again seeds a walk from them")
    elif c["trials"]:
        lines.append(f"- certificate: {c['trials']} trials met no state outside the explored set, so "
                     f"the missing probability mass is below {c['missing_mass_below_95']:.3g} at 95 %")
    return lines


def markdown(r) -> str:
    """``report.md`` of one store's report ``r``."""
    sc = r["scene"]
    lines = [
        f"# Campaign report: N = {sc['n']}, width {sc['width']:g}, gamma {sc['gamma']:g}",
        "",
        f"- trials {r['trials']} ({r['ms_trials']} MS), {r['states']} states ({r['states_sampled']} met "
        f"by trials), newest found at trial {r['last_new_trial']}; saturated: {r['saturated']} "
        f"(factor {r['saturation_factor']:g})",
        f"- cost: {r['wall_seconds']:.1f} s of wall time, {r['trials_per_second']:.1f} trials/s",
        f"- chance that the next trial finds a new state (Good-Turing f1/N_t): {r['p_new_good_turing']:.3g};"
        f" sample coverage {r['coverage']:.4f}",
        f"- Chao1: {r['chao1']:.1f} states (95 % {r['chao1_95'][0]:.1f} to {r['chao1_95'][1]:.1f}), a lower"
        " bound on N_s^tot: with probabilities spanning decades it is biased low",
        f"- further trials before the saturation rule can be met: at least "
        f"{r['further_trials_needed_at_least']} (about {r['further_seconds_at_measured_rate']:.0f} s at the"
        " measured rate)",
        f"- identity disagreements {r['identity_disagreements']}, spread violations {r['spread_violations']}",
        "",
        "The numerical side of the error (time step, force threshold) is in the engine's benchmark:"
        " `python -m mspackings.workflows.bench deposit`.",
        "",
        "Figures: " + ", ".join(f"[{f}]({f})" for f in r["figures"]),
        "",
    ]
    if "completeness" in r:
        lines += completeness_lines(r["completeness"]) + [""]
    return "\n".join(lines)

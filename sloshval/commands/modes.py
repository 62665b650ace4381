"""`sloshval modes`: linear natural frequencies and mode shapes (paper section 3.1, corrected eq. 20)."""

from __future__ import annotations

from sloshval.commands import _common


def register(sub) -> None:
    p = sub.add_parser("modes", help="linear modes: omega1, omega2 and mode shapes h2/h1",
                       description="Linear natural frequencies (eq. 20 with docs/errata.md item 5) and "
                                   "mode-shape ratios h2/h1 of the in-phase (low) and out-of-phase (high) modes, "
                                   "of the model options or of a scenario file's model (a [tank] scenario's too).")
    p.add_argument("scenario", metavar="SCENARIO", nargs="?",
                   help="a scenario file (TOML): its model's lam, mu, nu instead of the options")
    _common.add_model_options(p, unset=True)
    _common.add_json_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    # start-up: scipy loads only when this command runs (sloshval --help stays light)
    from sloshval.model.modes import eigh_check, linear_modes  # noqa: PLC0415  (defers scipy: sloshval.model.modes loads it)

    if args.scenario is not None:
        given = _common.model_options_given(args)
        if given:
            raise _common.CommandError(f"{', '.join(given)}: give the model options or a SCENARIO, not both "
                                       f"(SCENARIO {args.scenario!r} sets the model)", field=given[0])
        from sloshval.inputs.scenario import load_scenario  # noqa: PLC0415  (defers the scenario reader: a tank's finite elements load scipy)

        scenario = load_scenario(args.scenario)
        params = scenario.params
    else:
        params = _common.params_from_args(args)
    m = linear_modes(params)
    obj = m.as_dict()
    if args.scenario is not None:
        obj["scenario"] = scenario.name
    e = eigh_check(params)
    text = "\n".join([
        f"linear modes (nu={params.nu:g}, mu={params.mu:g}, lam={params.lam:g}); eigh(K, B) in brackets",
        f"  in-phase      omega1 = {m.omega1:.12g}  [{e.omega1:.12g}]   h2/h1 = {m.ratio_in_phase:.12g}  "
        f"[{e.ratio_in_phase:.12g}]",
        f"  out-of-phase  omega2 = {m.omega2:.12g}  [{e.omega2:.12g}]   h2/h1 = {m.ratio_out_of_phase:.12g}  "
        f"[{e.ratio_out_of_phase:.12g}]",
    ])
    _common.emit(args, obj, text)
    return 0

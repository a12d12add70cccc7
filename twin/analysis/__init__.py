"""Rig characterization on the twin: the thesis's standard tests, calibration, validation.

* :mod:`.stiffness` - static stiffness (§2.1.4, §2.2, Table 2.3) and dynamic
  stiffness Kd (§2.3, Figs. 2.10-2.12);
* :mod:`.steps` - closed-valve step tests, wn and C = 2 zeta wn (§5.1.4, Table 5.2);
* :mod:`.sysid` - swept-sine frequency responses Xs/Xd and second-order fits (§4.2.2-4.2.3, Eq. 4.5);
* :mod:`.frf` - the frequency-response estimate and the Eq. 4.5 fit themselves (any record);
* :mod:`.linearize` - python-control state-space model of the twin about its operating point;
* :mod:`.calibrate` - fit of the ``physical`` model's uncertain parameters to the validation targets;
* :mod:`.default_job` - the default job beside the passive valves (Table 7.3 case 2, Fig. 7.24; not judged);
* :mod:`.targets` - the validation targets and tolerances (read by calibrate and validate);
* :mod:`.validate` - the validation targets' measurements and verdicts; :mod:`.report` writes them as ``validation/report.md``;
* :mod:`.plots` - the PNGs.

Every test builds its scenarios in memory and runs :class:`twin.run.simulation.Simulation`;
grids run in parallel processes (:func:`.common.parallel_map`).

An app (docs/architecture.md): it may import the run API, the batch runner, everything below them and the other
apps; it runs scenarios through :func:`twin.api.run_scenario`.
"""

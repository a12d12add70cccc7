"""``twin linearize``: the linear model of :func:`twin.analysis.linear_twin.linearize` written to a folder.

``model.npz`` (A, B, C, D and the state, input and output names, loadable with ``numpy.load``), ``model.json`` (the
names with their units, the scaling, the operating point, how the conductance and the friction were taken, the
modes), ``bode.png`` (magnitude and phase of every output over every input against frequency in Hz, in the
outputs' and inputs' units) and, on the console, the modes table (natural frequency in rad/s and Hz, damping ratio).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .linear_twin import modes

MODEL_NPZ = "model.npz"
MODEL_JSON = "model.json"
BODE_PNG = "bode.png"


def write(model, folder: Path) -> list[Path]:
    """Write the model's files into ``folder`` (see the module's description); returns their paths."""
    from ..util.atomic import write_bytes, write_text
    from ..util.json_values import json_safe

    folder.mkdir(parents=True, exist_ok=True)
    import io

    buffer = io.BytesIO()
    np.savez(
        buffer,
        A=model.A,
        B=model.B,
        C=model.C,
        D=model.D,
        states=np.array(model.state_labels),
        inputs=np.array(model.input_labels),
        outputs=np.array(model.output_labels),
    )
    write_bytes(folder / MODEL_NPZ, buffer.getvalue())
    document = {
        "states": model.state_labels,
        "inputs": model.input_labels,
        "outputs": model.output_labels,
        "units": model.units,
        "scaling": model.scaling,
        "operating_point": model.operating_point,
        "linearization": model.linearization,
        "modes": modes(model),
    }
    write_text(folder / MODEL_JSON, json.dumps(json_safe(document), indent=2) + "\n")
    bode(model, folder / BODE_PNG)
    return [folder / MODEL_NPZ, folder / MODEL_JSON, folder / BODE_PNG]


def modes_table(model) -> str:
    """The modes as the console prints them."""
    lines = [f"  {'pole [rad/s]':>24}  {'wn [rad/s]':>11} {'f [Hz]':>8} {'zeta':>7}  kind"]
    for m in modes(model):
        pole = f"{m['real']:.4g} {'+' if m['imag'] >= 0 else '-'} {abs(m['imag']):.4g}j" if m["imag"] > 1e-9 else f"{m['real']:.4g}"
        if m["imag"] > 1e-9:
            kind = "oscillatory pair"
        elif m["wn_rad_s"] < 1e-9:
            kind = "integrator"
        else:
            kind = f"real, time constant {m['time_constant_s']:.3g} s"
        zeta = f"{m['zeta']:7.3f}" if math.isfinite(m["zeta"]) else f"{'-':>7}"
        lines.append(f"  {pole:>24}  {m['wn_rad_s']:11.4g} {m['wn_hz']:8.4g} {zeta}  {kind}")
    return "\n".join(lines)


def bode(model, path: Path, f_hz: tuple[float, float] = (0.05, 50.0)) -> None:
    """Magnitude (log) and phase [deg] of every output over every input against frequency [Hz], in physical units."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    from ..util.atomic import save_figure
    from .linear_twin import unscale

    physical = unscale(model)
    f = np.geomspace(*f_hz, 600)
    response = np.array([physical(2j * math.pi * fi) for fi in f])  # (frequency, outputs, inputs)
    inputs, outputs = physical.input_labels, physical.output_labels
    groups = list(dict.fromkeys(physical.units[y] for y in outputs))  # one magnitude row per output unit: m beside Pa would squash
    fig, axes = plt.subplots(len(groups) + 1, len(inputs), figsize=(5.5 * len(inputs) + 1, 2.6 * (len(groups) + 1) + 0.8), sharex=True, squeeze=False)
    for j, u in enumerate(inputs):
        phase = axes[-1, j]
        for i, y in enumerate(outputs):
            h = response[:, i, j]
            if not np.any(np.abs(h) > 0):
                continue
            row = groups.index(physical.units[y])
            axes[row, j].loglog(f, np.abs(h), label=f"{y} / {u}", lw=1.2, color=f"C{i}")
            phase.semilogx(f, np.degrees(np.unwrap(np.angle(h))), lw=1.2, color=f"C{i}", label=f"{y} / {u}")
        for row, unit in enumerate(groups):
            axes[row, j].set_ylabel(f"|H| [{unit} per {physical.units[u]}]")
            if axes[row, j].lines:
                axes[row, j].legend(fontsize=7, loc="best")
            axes[row, j].grid(alpha=0.3, which="both")
        for axis in (*(a.yaxis for a in axes[:-1, j]), phase.xaxis):  # plain numbers, not mathtext powers of ten
            axis.set_major_formatter(FormatStrFormatter("%g"))
            axis.set_minor_formatter(NullFormatter())
        axes[0, j].set_title(f"input {u} [{physical.units[u]}]", fontsize=10)
        phase.set_ylabel("phase [deg]")
        phase.grid(alpha=0.3, which="both")
        phase.set_xlabel("frequency [Hz]")
    point = physical.operating_point
    fig.suptitle(
        f"{point['scenario']}: the twin linearized with the valve at {point['voltage_v']:g} V (opening {point['opening']:.2f}); "
        f"{physical.linearization['conductance']}",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)

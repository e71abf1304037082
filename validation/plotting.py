"""Shared matplotlib set-up of the validation figures (Agg backend, imported only when plotting)."""

LAW_STYLES = {
    "Model A+G (α=3, β=1)": {"color": "#7f7f7f", "linestyle": ":"},
    "Model A": {"color": "k", "linestyle": "--"},
    "Model A+G": {"color": "k", "linestyle": "-"},
    "Model A+G, cavity pressure": {"color": "#17becf", "linestyle": "-."},
    "Frenning (P-1, default)": {"color": "#d62728", "linestyle": "-"},
    "Storåkers": {"color": "#2ca02c", "linestyle": "--"},
    "Storåkers (α=3)": {"color": "#2ca02c", "linestyle": ":"},
    "Thornton–Ning": {"color": "#9467bd", "linestyle": "--"},
    "Thornton–Ning (p_y=3σy)": {"color": "#9467bd", "linestyle": ":"},
    "Truncated geometry": {"color": "#8c564b", "linestyle": "--"},
    "Truncated geometry (α=3)": {"color": "#8c564b", "linestyle": ":"},
}
CASE_COLOURS = {0.3: "#1f77b4", 0.4: "#ff7f0e", 0.45: "#2ca02c", 0.49: "#d62728"}
"""Colour of an FEM case by ν; σy = 100 MPa solid, 200 MPa dashed (:func:`case_style`)."""


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "savefig.dpi": 130, "font.size": 9, "axes.grid": True,
                         "grid.alpha": 0.3, "legend.fontsize": 7.5, "legend.framealpha": 0.85})
    return plt


def case_style(case):
    """Line style of an FEM case: colour by ν, solid for σy = 100 MPa, dashed for 200 MPa."""
    return {"color": CASE_COLOURS.get(round(case.nu, 2), "k"),
            "linestyle": "-" if case.yield_stress < 150e6 else "--"}


def save(figure, path):
    """Save ``figure`` to ``path`` (PNG), close it, and return the path."""
    figure.savefig(path, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(figure)
    return path

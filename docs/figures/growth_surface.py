"""Draw ``docs/concepts/growth_surface.png``: the object, the growth surface and the tool.

Run from the repository's root (``.venv/bin/python docs/figures/growth_surface.py``); it
writes the figure the concepts page shows, the same bytes on every run. The object is a
disc, so that ``Theta(x) = |x - c| - R`` is the exact signed distance and the growth surface
``Theta(x) = delta`` is the concentric circle of radius ``R + delta``; ``delta`` and the
constraint error ``phi`` are drawn far larger than any real clearance, to be seen.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Arc, Circle, FancyArrowPatch, Polygon

OUT = Path(__file__).resolve().parents[1] / "concepts" / "growth_surface.png"

CENTRE = np.array([3.0, -0.2])  # the object's centre [m]
RADIUS = 1.6  # the object's radius [m]
DELTA = 0.3  # the clearance, exaggerated [m]
PHI = 0.2  # the tool's constraint error, exaggerated [m]
LINKS = (0.7, 0.6)  # the arm's link lengths [m]
TOOL_ANGLE = np.radians(170.0)  # where the tool is, seen from the object's centre

OBJECT = "#b0b7c0"
GROWTH = "#2ca02c"
ARM = ("#ff7f0e", "#1f77b4")


def point(angle: float, radius: float) -> np.ndarray:
    """The point at ``angle`` and ``radius`` from the object's centre."""
    return CENTRE + radius * np.array([np.cos(angle), np.sin(angle)])


def elbow_of(p: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The elbow (elbow up) of the 2-link arm whose tool is at ``p``, and its angles."""
    l1, l2 = LINKS
    c2 = (p @ p - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = -float(np.arccos(np.clip(c2, -1.0, 1.0)))
    q1 = float(np.arctan2(p[1], p[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
    return l1 * np.array([np.cos(q1), np.sin(q1)]), q1, q2


def arrow(ax: plt.Axes, start: np.ndarray, end: np.ndarray, **style: object) -> None:
    ax.add_patch(
        FancyArrowPatch(tuple(start), tuple(end), mutation_scale=14, shrinkA=0, shrinkB=0, **style)
    )


def draw() -> plt.Figure:
    plt.rcParams.update({"font.size": 11})
    fig, ax = plt.subplots(figsize=(7.5, 5.6), layout="constrained")
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_xlim(-0.35, 2.45)
    ax.set_ylim(-0.65, 1.45)

    # The object (Theta < 0), its surface (Theta = 0) and the growth surface (Theta = delta).
    ax.add_patch(Circle(tuple(CENTRE), RADIUS, facecolor=OBJECT, edgecolor="none", zorder=1))
    ax.add_patch(
        Circle(tuple(CENTRE), RADIUS, facecolor="none", edgecolor="black", linewidth=2, zorder=3)
    )
    ax.add_patch(
        Circle(
            tuple(CENTRE),
            RADIUS + DELTA,
            facecolor="none",
            edgecolor=GROWTH,
            linewidth=2,
            linestyle="--",
            zorder=3,
        )
    )
    ax.text(2.05, -0.2, "object\n$\\Theta(x) < 0$", ha="center", va="center")
    ax.text(-0.3, 1.35, "free space  $\\Theta(x) > 0$", ha="left", va="center")
    ax.annotate(
        "object surface\n$\\Theta(x) = 0$",
        xy=tuple(point(np.radians(128), RADIUS)),
        xytext=(1.95, 0.6),
        ha="left",
        va="center",
        arrowprops={"arrowstyle": "-", "color": "black", "linewidth": 0.8},
    )
    ax.annotate(
        "growth surface  $\\Theta(x) = \\delta$",
        xy=tuple(point(np.radians(140), RADIUS + DELTA)),
        xytext=(0.35, 1.1),
        ha="left",
        va="center",
        color=GROWTH,
        arrowprops={"arrowstyle": "-", "color": GROWTH, "linewidth": 0.8},
    )

    # The clearance delta, between the two surfaces.
    angle = np.radians(193)
    arrow(
        ax,
        point(angle, RADIUS),
        point(angle, RADIUS + DELTA),
        arrowstyle="<|-|>",
        color="black",
        linewidth=1,
    )
    ax.text(
        *point(angle, RADIUS + DELTA / 2) + np.array([0.0, -0.06]),
        "$\\delta$",
        ha="center",
        va="top",
    )

    # The arm and its tool point p(q), PHI beyond the growth surface.
    p = point(TOOL_ANGLE, RADIUS + DELTA + PHI)
    elbow, q1, q2 = elbow_of(p)
    base = np.zeros(2)
    for (a, b), colour in zip(((base, elbow), (elbow, p)), ARM, strict=True):
        ax.plot(*np.transpose([a, b]), color=colour, linewidth=6, solid_capstyle="round", zorder=4)
    for joint in (base, elbow):
        ax.add_patch(Circle(tuple(joint), 0.035, facecolor="white", edgecolor="black", zorder=5))
    ax.add_patch(
        Polygon(
            [(-0.1, -0.12), (0.1, -0.12), (0.0, 0.0)], facecolor="0.4", edgecolor="black", zorder=3
        )
    )
    ax.add_patch(Circle(tuple(p), 0.028, facecolor="black", zorder=6))
    ax.text(p[0] - 0.06, p[1] - 0.04, "$p(q)$", ha="right", va="top")
    ax.add_patch(Arc((0, 0), 0.4, 0.4, theta1=0, theta2=np.degrees(q1), linewidth=1, zorder=4))
    ax.plot([0, 0.3], [0, 0], color="0.3", linewidth=0.8, linestyle=":")
    ax.text(0.22, 0.05, "$q_1$", ha="left", va="bottom")
    along = np.degrees(q1)
    ax.add_patch(
        Arc(
            tuple(elbow),
            0.36,
            0.36,
            theta1=along + np.degrees(q2),
            theta2=along,
            linewidth=1,
            zorder=4,
        )
    )
    reach = elbow / np.linalg.norm(elbow)
    ax.plot(*np.transpose([elbow, elbow + 0.28 * reach]), color="0.3", linewidth=0.8, linestyle=":")
    ax.text(*(elbow + np.array([0.21, -0.06])), "$q_2$", ha="left", va="center")

    # The normal at the tool, and phi = Theta(p) - delta along it.
    normal = np.array([np.cos(TOOL_ANGLE), np.sin(TOOL_ANGLE)])
    up = np.array([normal[1], -normal[0]])  # along the surface, above the tool
    surface, foot = point(TOOL_ANGLE, RADIUS), point(TOOL_ANGLE, RADIUS + DELTA)
    start = surface + 0.22 * up
    arrow(
        ax, start, start + 0.42 * normal, arrowstyle="-|>", color="#d62728", linewidth=1.5, zorder=5
    )
    ax.text(
        *(start + 0.2 * normal + 0.05 * up),
        "$n = \\nabla\\Theta \\,/\\, \\|\\nabla\\Theta\\|$",
        color="#d62728",
        ha="center",
        va="bottom",
    )
    for end in (foot, p):
        ax.plot(
            *np.transpose([end - 0.03 * up, end - 0.17 * up]),
            color="black",
            linewidth=0.8,
            zorder=6,
        )
    arrow(
        ax,
        foot - 0.14 * up,
        p - 0.14 * up,
        arrowstyle="<|-|>",
        color="black",
        linewidth=1,
        zorder=6,
    )
    ax.annotate(
        "$\\varphi(q) = \\Theta(p(q)) - \\delta$\n(zero on the growth surface)",
        xy=tuple(0.5 * (foot + p) - 0.14 * up),
        xytext=(0.05, -0.45),
        ha="left",
        va="center",
        arrowprops={"arrowstyle": "-", "color": "black", "linewidth": 0.8},
    )
    return fig


def main() -> None:
    fig = draw()
    fig.savefig(OUT, dpi=150, metadata={"Software": None})
    plt.close(fig)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()

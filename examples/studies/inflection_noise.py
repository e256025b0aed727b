"""How the noise-aware inflection (``crepe_model.tensile.inflection_strain``) copes with lab
noise. Synthetic curves of 3000 samples over 20% strain, with a given tangent modulus and noise
of 0.5-2% of the peak load, are averaged into 100 strain bins as ``crepe compare`` does, and
the inflection is looked for in each of ``--draws`` noise draws:

    python examples/studies/inflection_noise.py [--draws 40]

docs/validation.md has the table.
"""

import argparse
import sys

import numpy as np

from crepe_model.cli import Parser, count, run_command
from crepe_model.compare import Curve, binned
from crepe_model.tensile import inflection_strain

MODULI = {  # tangent modulus (Pa) against strain; where its lowest point is
    "straight, 20 MPa": lambda e: np.full_like(e, 20e6),
    "convex, 5 + 400 e + 3000 e^2 MPa": lambda e: 5e6 + 400e6 * e + 3e9 * e**2,
    "softening then stiffening, 15 - 200 e + 1500 e^2 MPa (lowest at 6.67%)":
        lambda e: 15e6 - 200e6 * e + 1500e6 * e**2,
    "a bump, 10 + 100 e + 8 exp(-((e - 0.07)/0.015)^2) MPa (lowest at 9.55%)":
        lambda e: 10e6 + 100e6 * e + 8e6 * np.exp(-(((e - 0.07) / 0.015) ** 2)),
}
NOISES = (0.0, 0.005, 0.01, 0.02)


def noisy_lab_curve(modulus, noise: float, seed: int) -> Curve:
    """A curve of 3000 samples over 20% strain with the tangent modulus ``modulus(strain)``
    and noise of ``noise`` x its peak stress, averaged into 100 strain bins."""
    strain = np.linspace(0.0, 0.2, 3000)
    tangent = modulus(strain)
    stress = np.concatenate([[0.0], np.cumsum(0.5 * (tangent[1:] + tangent[:-1])
                                              * np.diff(strain))])
    stress += noise * stress.max() * np.random.default_rng(seed).standard_normal(strain.size)
    return binned(Curve(strain, stress, "stress"))


def found(modulus, noise: float, draws: int) -> np.ndarray:
    """The inflection strain of each draw (nan where none was found)."""
    curves = (noisy_lab_curve(modulus, noise, seed) for seed in range(draws if noise else 1))
    return np.array([inflection_strain(curve.strain, curve.load) for curve in curves])


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--draws", type=count(1), default=40,
                   help="noise draws per curve and noise level (an integer >= 1; default 40)")
    return p


def main() -> None:
    args = parser().parse_args()
    for name, modulus in MODULI.items():
        print(name)
        for noise in NOISES:
            strains = found(modulus, noise, args.draws)
            hits = strains[np.isfinite(strains)]
            where = (f", {100 * hits.min():.1f}-{100 * hits.max():.1f}% strain" if hits.size
                     else "")
            print(f"  noise {100 * noise:3.1f}% of the peak: found in {hits.size} of "
                  f"{strains.size}{where}")


if __name__ == "__main__":
    sys.exit(run_command(main))

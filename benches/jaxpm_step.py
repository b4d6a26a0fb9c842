"""The side-by-side reference of issue 16: one step of the public JAX particle-mesh code
jaxpm (CIC paint, FFT Poisson, gradient, CIC read, kick, drift, periodic wrap) with the
same particle count and grid as `vplanet bench`, on the same machine.

    python3 -m venv /tmp/jaxenv && /tmp/jaxenv/bin/pip install jax jaxpm packaging
    /tmp/jaxenv/bin/python benches/jaxpm_step.py [--particles 1000000] [--grid 128] [--steps 15]

Prints the median milliseconds per step over `--steps` jitted steps (after the compile
and two warm-up steps), with the jax and jaxpm versions. The particles are uniform in
the box (jaxpm's paint and read cost does not depend on where they are).
"""

import argparse
import importlib.metadata
import statistics
import time

import jax
import jax.numpy as jnp
from jaxpm.distributed import fft3d, ifft3d
from jaxpm.kernels import fftk, gradient_kernel, invlaplace_kernel
from jaxpm.painting import _cic_paint_impl, _cic_read_impl


def pm_forces(positions, mesh_shape):
    """jaxpm's `pm.pm_forces` (absolute positions, no long-range split) for a flat list
    of particles: the public `cic_paint`/`cic_read` of jaxpm 0.1.6 reshape the positions
    to the mesh shape (one particle per cell), so this calls their implementations,
    which take any number of particles."""
    delta_k = fft3d(_cic_paint_impl(jnp.zeros(mesh_shape), positions))
    kvec = fftk(delta_k)
    pot_k = delta_k * invlaplace_kernel(kvec)
    return jnp.stack(
        [_cic_read_impl(ifft3d(-gradient_kernel(kvec, i) * pot_k), positions) for i in range(3)],
        axis=-1,
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=int, default=1_000_000)
    ap.add_argument("--grid", type=int, default=128)
    ap.add_argument("--steps", type=int, default=15)
    a = ap.parse_args()
    g = a.grid
    mesh = (g, g, g)
    pos = jax.random.uniform(jax.random.PRNGKey(0), (a.particles, 3)) * g
    vel = jnp.zeros_like(pos)

    @jax.jit
    def step(pos, vel):
        f = pm_forces(pos, mesh_shape=mesh)
        vel = vel + 1e-3 * f
        pos = jnp.mod(pos + 1e-3 * vel, g)
        return pos, vel

    for _ in range(3):  # compile, warm up
        pos, vel = step(pos, vel)
    pos.block_until_ready()
    times = []
    for _ in range(a.steps):
        t = time.perf_counter()
        pos, vel = step(pos, vel)
        pos.block_until_ready()
        times.append((time.perf_counter() - t) * 1e3)
    print(
        f"jaxpm {importlib.metadata.version('jaxpm')} "
        f"jax {jax.__version__}, {a.particles} particles, {g}^3, "
        f"{jax.device_count()} device(s) {jax.devices()[0].platform}: "
        f"median {statistics.median(times):.1f} ms per step over {a.steps} steps"
    )


if __name__ == "__main__":
    main()

"""Many vehicles of one model, their water loads computed in one vectorized pass per substep.

MuJoCo still steps each ``MjData`` (``mj_step1``/``mj_step2`` per simulation: the
implicit added mass must enter ``data.M`` between them, which ``mujoco.batch`` allows
only through C callbacks), but :func:`duck_env.sim.hydrodynamic_loads` runs once over all
of them, so the per-simulation Python work is a few calls instead of ~20 NumPy ops.
Each simulation follows exactly the arithmetic of :class:`~duck_env.sim.DuckSim`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from duck_env.config import DuckConfig
from duck_env.sim import DuckSim, HydroState, hydrodynamic_loads, reset_data, velocities_sane


class BatchDuckSim:
    """``num_sims`` vehicles of one config, stepped together.

    Attributes: ``model`` (shared, with constraint weights calibrated as in ``DuckSim``),
    ``datas`` (one ``MjData`` each), ``diverged`` (bool per simulation; a diverged
    simulation is no longer stepped until :meth:`reset`), ``last_hydro`` (batched
    :class:`HydroState` of the last substep, rows in ``last_ids`` order).
    """

    def __init__(self, config: DuckConfig | None = None, num_sims: int = 1):
        if not (isinstance(num_sims, (int, np.integer)) and num_sims >= 1):
            raise ValueError(f"num_sims must be an integer >= 1, got {num_sims!r}")
        self._template = DuckSim(config)
        self.config = self._template.config
        self.model, self.index, self.tables = (
            self._template.model, self._template.index, self._template.tables
        )
        self.num_sims = int(num_sims)
        self.datas = [mujoco.MjData(self.model) for _ in range(self.num_sims)]
        self.diverged = np.zeros(self.num_sims, dtype=bool)
        self.last_hydro: HydroState | None = None
        self.last_ids = np.arange(0)
        self._bodies, self._roots = self._template._bodies, self._template._roots
        self._m_index = self._template._m_index
        for i in range(self.num_sims):
            self.reset(i)

    def rest_qpos(self) -> np.ndarray:
        """See :meth:`DuckSim.rest_qpos`."""
        return self._template.rest_qpos()

    def reset(self, i: int, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None):
        """Reset simulation ``i`` as :meth:`DuckSim.reset` does."""
        reset_data(self.model, self.datas[i], self.rest_qpos() if qpos is None else qpos, qvel)
        self.diverged[i] = False

    def step(self, ids: np.ndarray | None = None) -> np.ndarray:
        """One physics substep of simulations ``ids`` (default: all not diverged).

        Returns the ids stepped. Simulations that diverge in this substep are flagged in
        ``diverged`` (and skipped from then on) instead of raising.
        """
        ids = np.flatnonzero(~self.diverged) if ids is None else np.asarray(ids)
        ids = ids[~self.diverged[ids]]
        model, datas = self.model, self.datas
        active = [datas[i] for i in ids]
        for data in active:
            mujoco.mj_step1(model, data)
        if active:
            qfrc, inertia, self.last_hydro = hydrodynamic_loads(
                self.tables, model.opt.timestep,
                np.stack([d.xpos[self._bodies] for d in active]),
                np.stack([d.xmat[self._bodies] for d in active]).reshape(len(ids), -1, 3, 3),
                np.stack([d.subtree_com[self._roots] for d in active]),
                np.stack([d.cdof for d in active]),
                np.stack([d.cdof_dot for d in active]),
                np.stack([d.qvel for d in active]),
            )
            m_add = inertia.reshape(len(ids), -1)[:, self._m_index]
            for k, data in enumerate(active):
                data.qfrc_applied[:] = qfrc[k]
                data.M[:] += m_add[k]
                mujoco.mj_factorM(model, data)
                mujoco.mj_step2(model, data)
                if not velocities_sane(data.qvel):
                    self.diverged[ids[k]] = True
        self.last_ids = ids
        return ids

    def stacked(self, name: str, ids: np.ndarray | None = None) -> np.ndarray:
        """``MjData`` field ``name`` of simulations ``ids`` (default all), stacked."""
        ids = range(self.num_sims) if ids is None else ids
        if len(ids) == 0:
            return np.empty((0,) + np.shape(getattr(self.datas[0], name)))
        return np.stack([getattr(self.datas[i], name) for i in ids])

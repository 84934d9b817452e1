"""Compiled MuJoCo models kept per robot and variant, so that many runs share one compilation."""

from __future__ import annotations

from typing import Any

from biped_balance.model.params import TwoLinkParams
from biped_balance.mujoco.engine import compile_model
from biped_balance.mujoco.nao import nao_mjcf
from biped_balance.mujoco.twin import twin_mjcf

__all__ = ["ModelCache"]


class ModelCache:
    """Compiles each distinct twin or NAO model once and hands the same ``MjModel`` back after.

    A model is keyed by its MJCF text, so two requests that describe the same
    model (e.g. an option given at its default) share one compilation.
    """

    def __init__(self) -> None:
        self._models: dict[str, Any] = {}

    def _get(self, mjcf: str) -> Any:
        if mjcf not in self._models:
            self._models[mjcf] = compile_model(mjcf)
        return self._models[mjcf]

    def __len__(self) -> int:
        """The number of models compiled."""
        return len(self._models)

    def twin(self, params: TwoLinkParams, **options: Any) -> Any:
        """The compiled twin of ``params`` with the options of :func:`~biped_balance.mujoco.twin.twin_mjcf`.

        Parameters
        ----------
        params : TwoLinkParams
            Model constants of the twin.
        **options
            Keyword options of :func:`~biped_balance.mujoco.twin.twin_mjcf`.

        Returns
        -------
        mujoco.MjModel
            The compiled model, compiled once per distinct MJCF text.
        """
        return self._get(twin_mjcf(params, **options))

    def nao(self, **options: Any) -> Any:
        """The compiled NAO model with the options of :func:`~biped_balance.mujoco.nao.nao_mjcf`.

        Parameters
        ----------
        **options
            Keyword options of :func:`~biped_balance.mujoco.nao.nao_mjcf`.

        Returns
        -------
        mujoco.MjModel
            The compiled model, compiled once per distinct MJCF text.
        """
        return self._get(nao_mjcf(**options))

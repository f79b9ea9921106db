"""One formula for two array types: numpy on the CPU path, torch on a device-resident world.

The readings, observation, reward and height-scan formulas are written once, against the
functions that numpy and torch spell the same way (`sum`, `exp`, `where`, `stack`,
`concatenate`, `einsum`, `clip`, `arctan2`, ... with `axis=`); `array_namespace` picks the module
from the inputs, the way the array API standard's `array_namespace` does. The few operations the
two spell differently (copy, dtype casts, building from host values) are the helpers below, so
no formula carries an `if torch` branch. torch is imported only when a torch tensor is passed, so
the CPU path and the ROS nodes never need it here.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar

import numpy as np

Array = Any  # numpy.ndarray or torch.Tensor
F = TypeVar("F", bound=Callable[..., Any])


def is_torch(x: object) -> bool:
    return type(x).__module__.startswith("torch")


def array_namespace(*arrays: object) -> ModuleType:
    """The module of the arrays: torch if any is a torch tensor, else numpy."""
    for a in arrays:
        if is_torch(a):
            import torch

            return torch
    return np


def copy(x: Array) -> Array:
    return x.clone() if is_torch(x) else x.copy()


def to_float(x: Array, like: Array | None = None) -> Array:
    """`x` (bool, int or float) in the float type of `like`; float64 on numpy, torch's
    default float type on torch, when `like` is None.
    """
    if is_torch(x):
        import torch

        return x.to(like.dtype if like is not None else torch.get_default_dtype())
    return np.asarray(x, dtype=like.dtype if like is not None else np.float64)


def to_int(x: Array) -> Array:
    """Truncate toward zero to int64 (numpy's astype, torch's .long())."""
    return x.long() if is_torch(x) else x.astype(np.int64)


def zeros(shape: tuple[int, ...], like: Array | None = None, dtype: str | None = None) -> Array:
    """Zeros of `like`'s kind, device and dtype, or of `dtype` ("int64", "bool", "float32");
    float64 numpy without `like`.
    """
    if is_torch(like):
        return like.new_zeros(shape, dtype=_dtype(like, dtype))
    return np.zeros(shape, dtype=dtype or (like.dtype if like is not None else np.float64))


def _dtype(ref: Array, name: str | None) -> object:
    """The dtype called `name` in `ref`'s library (None: None)."""
    if name is None or not isinstance(name, str):
        return name
    if is_torch(ref):
        import torch

        return getattr(torch, name)
    return np.dtype(name)


def concat_float32(parts: list[Array], axis: int = -1) -> Array:
    """Concatenate along `axis` into float32 (the policy's and the critic's input type)."""
    xp = array_namespace(*parts)
    if xp is np:
        return np.concatenate(parts, axis=axis, dtype=np.float32)
    return xp.concatenate([p.to(xp.float32) for p in parts], axis=axis)


def like(values: object, ref: Array, dtype: str | None = None) -> Array:
    """Host values (a number, list or numpy array) as an array of `ref`'s kind: a tensor on
    `ref`'s device in `ref`'s (or `dtype`'s) type, or, for a numpy `ref`, a numpy array that
    keeps the values' own dtype unless `dtype` is given (numpy's promotion then applies as
    if the values had been used directly).
    """
    if is_torch(ref):
        import torch

        host = np.asarray(values)
        if not host.flags.writeable:  # a broadcast view: torch wants memory it may own
            host = host.copy()
        return torch.as_tensor(host, dtype=_dtype(ref, dtype) or ref.dtype, device=ref.device)
    return np.asarray(values, dtype=_dtype(ref, dtype))


def to_numpy(x: Array) -> np.ndarray:
    """A host numpy array of `x` (a copy from a device tensor; `x` itself if it is numpy)."""
    if is_torch(x):
        return x.detach().cpu().numpy()
    return np.asarray(x)


class Uniform:
    """Float32 U(low, high) draws of `ref`'s kind: from the numpy `rng` (so a numpy env's
    stream is unchanged), or for torch from a generator on `ref`'s device seeded with `seed`.
    """

    def __init__(self, ref: Array, rng: np.random.Generator, seed: int) -> None:
        self.rng, self.generator = rng, None
        if is_torch(ref):
            import torch

            self.generator = torch.Generator(device=ref.device).manual_seed(seed)

    def __call__(self, shape: tuple[int, ...], low: float, high: float) -> Array:
        if self.generator is None:
            return self.rng.uniform(low, high, shape).astype(np.float32)
        import torch

        g = self.generator
        unit = torch.rand(shape, generator=g, device=g.device, dtype=torch.float32)
        return low + (high - low) * unit


def torch_inference(method: F) -> F:
    """Run a method of an object whose `arrays` is "torch" under torch.inference_mode().

    Env state is data, never a graph: without this, state tensors a step made inside a
    caller's inference_mode (PPO's rollout) could not be updated in place by a later call
    outside it (torch refuses in-place updates of inference tensors there).
    """

    @functools.wraps(method)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        if getattr(self, "arrays", "numpy") != "torch":
            return method(self, *args, **kwargs)
        import torch

        with torch.inference_mode():
            return method(self, *args, **kwargs)

    return wrapper  # type: ignore[return-value]

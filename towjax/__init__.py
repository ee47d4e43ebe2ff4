"""towjax: batched, differentiable simulation of ship towing systems in JAX.

Importing towjax changes no global setting (neither JAX's configuration nor Matplotlib's
backend). towjax computes in float64: call ``towjax.enable_x64()`` before using it from Python
(the ``towjax`` command does it itself).
"""

__version__ = "0.1.0"


def enable_x64() -> None:
    """Turn on JAX's 64-bit mode (``jax_enable_x64``), which towjax's simulations need.

    Idempotent; call it before building cases or arrays. This is a process-wide JAX setting, so
    towjax does not make it at import.
    """
    import jax

    if not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)


def require_x64() -> None:
    """Raise ``RuntimeError`` unless JAX's 64-bit mode is on (see ``enable_x64``): for the entry
    points that build cases, so that a float32 run fails loudly instead of running imprecisely."""
    import jax

    if not jax.config.jax_enable_x64:
        raise RuntimeError(
            "towjax computes in float64 but JAX's jax_enable_x64 is off: call towjax.enable_x64() first "
            "(importing towjax no longer turns it on)"
        )


__all__ = ["__version__", "enable_x64", "require_x64"]

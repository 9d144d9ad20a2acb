"""The life cycle the PyBullet worlds share: one client each, an optional temporary URDF file,
closed once (idempotent), as a context manager or when the world is collected; and the parts a
world holds that ask its client (:class:`WorldPart`), refused once it is closed."""

from __future__ import annotations

import os


class WorldPart:
    """A part of a world that asks the world's PyBullet client (its ground truth, a held tool):
    it holds the client until :meth:`world_closed`, then refuses (RuntimeError)."""

    def __init__(self, client) -> None:
        self._client = client

    @property
    def client(self):
        """The world's PyBullet client (RuntimeError once the world is closed)."""
        if self._client is None:
            raise RuntimeError("the world is closed")
        return self._client

    def world_closed(self) -> None:
        """The world disconnected its client: every later call that asks PyBullet is refused."""
        self._client = None


class BulletWorld:
    """A world that owns one PyBullet client (``self._client``, a ``BulletClient``), the
    :class:`WorldPart` objects it gave that client to (``self._world_parts``), and, where it wrote
    one, a temporary URDF file (``self._temporary_urdf``, a path) that :meth:`close` removes."""

    _client = None
    _world_parts: tuple[WorldPart, ...] = ()
    _temporary_urdf: str | None = None

    def close(self) -> None:
        """Disconnect from PyBullet and remove the temporary URDF (idempotent)."""
        for part in self._world_parts:
            part.world_closed()
        if self._client is not None:
            try:
                self._client.disconnect()
            except Exception:  # already disconnected
                pass
            self._client = None
        if self._temporary_urdf is not None:
            try:
                os.unlink(self._temporary_urdf)
            except OSError:
                pass
            self._temporary_urdf = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    @property
    def client(self):
        """The PyBullet client (a ``BulletClient``: call ``pybullet`` functions as its methods)."""
        if self._client is None:
            raise RuntimeError("the world is closed")
        return self._client

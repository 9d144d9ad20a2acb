"""The life cycle the PyBullet worlds share: one client each, an optional temporary URDF file,
closed once (idempotent), as a context manager or when the world is collected."""

from __future__ import annotations

import os


class BulletWorld:
    """A world that owns one PyBullet client (``self._client``, a ``BulletClient``) and, where it
    wrote one, a temporary URDF file (``self._temporary_urdf``, a path) that :meth:`close` removes."""

    _client = None
    _temporary_urdf: str | None = None

    def close(self) -> None:
        """Disconnect from PyBullet and remove the temporary URDF (idempotent)."""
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

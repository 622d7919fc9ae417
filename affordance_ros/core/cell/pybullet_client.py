"""The lifecycle of an object that owns a PyBullet DIRECT client (ArmKinematics, SimCell):
connect, close once, as a context manager or when garbage collected."""

from __future__ import annotations

from typing import Self

import pybullet as p


class PyBulletClientOwner:
    """Base of a class whose __init__ calls `_connect()`; subclasses free what else they hold
    in `_release()`."""

    client: int

    def _connect(self) -> int:
        self.client = p.connect(p.DIRECT)
        self._closed = False
        return self.client

    def close(self) -> None:
        """Disconnect the client, then release the rest."""
        # Once: PyBullet reuses client ids, so a second close (e.g. from __del__) could
        # otherwise disconnect another owner's client. An object whose __init__ failed before
        # connecting has no _closed and nothing to close.
        if getattr(self, "_closed", True):
            return
        self._closed = True
        if p.isConnected(self.client):
            p.disconnect(self.client)
        self._release()

    def _release(self) -> None:
        """Free what the subclass holds besides its client (called once, by close)."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

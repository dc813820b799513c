"""The cascade's warm starts as a flat table of numbers, so that a Drake system can keep them in
its discrete state (and two Contexts of one Diagram warm-start independently)."""

import numpy as np

# A program's key: (level, null-space dimension, inequality rows, inherited rows).
KEY_SIZE = 4


class WarmStartTable:
    """Per program key, y of that program's last solve, in `capacity` slots of
    [used (1); key (KEY_SIZE); y (num_variables)] on one flat array.

    The table reads and writes the array it is bound to (`bind`): its own by default, or a
    slice of a system's next discrete state, which Drake fills with the current state before
    the update. Slots are given in order of first use; with every slot used, the next new key
    takes the slot used longest ago for a first solve (round robin), so a run with more than
    `capacity` program shapes warm-starts its oldest shapes cold again.
    """

    def __init__(self, num_variables: int, capacity: int = 32):
        self.num_variables = num_variables
        self.capacity = capacity
        self.slot_size = 1 + KEY_SIZE + num_variables
        self.size = capacity * self.slot_size + 1  # + the round-robin cursor
        self._own = np.zeros(self.size)
        self.bind(self._own)

    def bind(self, values: np.ndarray) -> None:
        """Reads and writes `values` (shape (size,)) from now on."""
        self._values = values
        self._slots = values[:-1].reshape(self.capacity, self.slot_size)

    def unbind(self) -> None:
        """Back to the table's own array."""
        self.bind(self._own)

    def _find(self, key) -> int:
        slots = self._slots
        used = slots[:, 0] == 1.0
        if not used.any():
            return -1
        match = np.flatnonzero(used & np.all(slots[:, 1:1 + KEY_SIZE] == key, axis=1))
        return int(match[0]) if match.size else -1

    def get(self, key):
        """y of the last solve of program `key`, or None."""
        slot = self._find(key)
        return None if slot < 0 else self._slots[slot, 1 + KEY_SIZE:].copy()

    def __setitem__(self, key, y) -> None:
        slot = self._find(key)
        if slot < 0:
            unused = np.flatnonzero(self._slots[:, 0] != 1.0)
            if unused.size:
                slot = int(unused[0])
            else:
                slot = int(self._values[-1]) % self.capacity
                self._values[-1] = (slot + 1) % self.capacity
            self._slots[slot, 0] = 1.0
            self._slots[slot, 1:1 + KEY_SIZE] = key
        self._slots[slot, 1 + KEY_SIZE:] = y

    def clear(self) -> None:
        """No warm starts."""
        self._values[:] = 0.0

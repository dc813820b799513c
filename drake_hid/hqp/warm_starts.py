"""The cascade's warm starts as a flat table of numbers, so that a Drake system can keep them in
its discrete state (and two Contexts of one Diagram warm-start independently): each program's
last solution, and which levels' deferrals the last solve found wrong."""

import numpy as np

from drake_hid.compiled import kernel

# A program's key: (level, null-space dimension, inequality rows, inherited rows).
KEY_SIZE = 4

# Levels whose refused deferral the table keeps, as the bits of one float (exact up to 2^53;
# deeper levels are always tried deferred first).
FORCED_LEVELS = 52


@kernel
def find_slot(slots, k0, k1, k2, k3):
    """The first used slot holding key (k0, k1, k2, k3), or -1."""
    for slot in range(slots.shape[0]):
        if (slots[slot, 0] == 1.0 and slots[slot, 1] == k0 and slots[slot, 2] == k1
                and slots[slot, 3] == k2 and slots[slot, 4] == k3):
            return slot
    return -1


@kernel
def store_slot(slots, cursor, k0, k1, k2, k3, y):
    """y into the slot of key (k0, k1, k2, k3): its own, else the first unused one, else the
    one the round-robin cursor (cursor[0]) names, which then moves on."""
    slot = find_slot(slots, k0, k1, k2, k3)
    if slot < 0:
        for candidate in range(slots.shape[0]):
            if slots[candidate, 0] != 1.0:
                slot = candidate
                break
        if slot < 0:
            slot = int(cursor[0]) % slots.shape[0]
            cursor[0] = (slot + 1) % slots.shape[0]
        slots[slot, 0] = 1.0
        slots[slot, 1] = k0
        slots[slot, 2] = k1
        slots[slot, 3] = k2
        slots[slot, 4] = k3
    slots[slot, 1 + KEY_SIZE:] = y


class WarmStartTable:
    """Per program key, y of that program's last solve, in `capacity` slots of
    [used (1); key (KEY_SIZE); y (num_variables)] on one flat array, then the round-robin cursor
    (1) and the levels whose deferral the last solve found wrong (1, bit k for level k, k <
    FORCED_LEVELS), so that the next one solves their QPs without trying the deferrals first.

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
        self._slots_size = capacity * self.slot_size
        self.size = self._slots_size + 2
        self._own = np.zeros(self.size)
        self.bind(self._own)

    def bind(self, values: np.ndarray) -> None:
        """Reads and writes `values` (shape (size,)) from now on."""
        self._values = values
        end = self._slots_size
        self._slots = values[:end].reshape(self.capacity, self.slot_size)
        self._cursor = values[end:end + 1]
        self._forced = end + 1

    @property
    def slots(self) -> np.ndarray:
        """The slots, (capacity, slot_size), a view of the bound array (for compiled code)."""
        return self._slots

    @property
    def cursor(self) -> np.ndarray:
        """The round-robin cursor, (1,), a view of the bound array."""
        return self._cursor

    @property
    def forced_bits(self) -> int:
        """Bit k set where the next solve takes level k's QP at once (read from the bound
        array: one scalar, so that a tick with none costs no array call)."""
        return int(self._values[self._forced])

    @forced_bits.setter
    def forced_bits(self, bits: int) -> None:
        self._values[self._forced] = float(bits)

    @property
    def forced_levels(self) -> tuple:
        """The levels whose QP the next solve takes at once, in order."""
        bits = self.forced_bits
        return tuple(k for k in range(FORCED_LEVELS) if bits >> k & 1)

    def unbind(self) -> None:
        """Back to the table's own array."""
        self.bind(self._own)

    def _find(self, key) -> int:
        return find_slot(self._slots, float(key[0]), float(key[1]), float(key[2]),
                          float(key[3]))

    def get(self, key):
        """y of the last solve of program `key`, or None."""
        slot = self._find(key)
        return None if slot < 0 else self._slots[slot, 1 + KEY_SIZE:].copy()

    def __setitem__(self, key, y) -> None:
        store_slot(self._slots, self._cursor, float(key[0]), float(key[1]),
                   float(key[2]), float(key[3]), np.asarray(y, dtype=float))

    def clear(self) -> None:
        """No warm starts, no level forced."""
        self._values[:] = 0.0

"""Reference answers the tests check the library against: slow, plain and
obviously right (never used by the library)."""
import numpy as np


def brute_force_neighbour_lists(position: np.ndarray, radius: float) -> list[np.ndarray]:
    """Each particle's neighbours closer than radius, by comparing every pair: O(N^2)."""
    result = []
    for a in range(len(position)):
        d2 = np.sum((position - position[a]) ** 2, axis=1)
        found = np.flatnonzero(d2 < radius * radius)
        result.append(found[found != a])
    return result

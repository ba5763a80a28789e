"""The reference thesis' published values (tables 5.1, 5.2 and 5.3), shown beside ours in the reports and
always labelled as the reference's. Their LAD column is a GLAD model trained on the perfect assistant's
demonstrations; until ``lad.learn`` lands, our nearest column is that perfect (simulated) assistant itself.

Units as in our metrics: lap time [s], path distance [m] (the thesis reports cm), escape fraction and
interventions as fractions and counts.
"""

from __future__ import annotations

# metric -> (optimal mean, std), (disability mean, std), (LAD mean, std), LAD improvement, optimal recovery
THESIS_ASSISTIVE = {
    "table-5.1": {
        "lap_time": ((179.3, 4.8), (325.7, 23.8), (247.9, 11.6), 0.239, 0.532),
        "path_distance": ((0.087, 0.003), (0.230, 0.016), (0.162, 0.011), 0.294, 0.475),
        "escape_fraction": ((0.020, 0.008), (0.233, 0.014), (0.036, 0.008), 0.846, 0.924),
        "interventions": ((0.0, 0.0), (3.2, 1.2), (0.2, 0.4), 0.938, 0.938),
    },
    "table-5.2": {
        "lap_time": ((179.3, 4.8), (298.7, 26.9), (252.8, 9.8), 0.153, 0.384),
        "path_distance": ((0.087, 0.003), (0.208, 0.002), (0.150, 0.013), 0.278, 0.480),
        "escape_fraction": ((0.020, 0.008), (0.218, 0.052), (0.054, 0.018), 0.752, 0.828),
        "interventions": ((0.0, 0.0), (2.0, 0.6), (0.8, 0.4), 0.600, 0.600),
    },
}
THESIS_LAPS = 5  # laps behind each of the thesis' means (thesis §5.4.1)

# Table 5.3, LAD improvement of driver i assisted by model j: metric -> {(driver, model): improvement}
THESIS_PERSONALISATION = {
    "lap_time": {(1, 1): 0.239, (1, 2): -0.355, (2, 1): -0.312, (2, 2): 0.153},
    "path_distance": {(1, 1): 0.294, (1, 2): -0.471, (2, 1): -0.427, (2, 2): 0.278},
    "escape_fraction": {(1, 1): 0.846, (1, 2): 0.589, (2, 1): 0.423, (2, 2): 0.752},
    "interventions": {(1, 1): 0.938, (1, 2): -0.312, (2, 1): -0.100, (2, 2): 0.600},
}

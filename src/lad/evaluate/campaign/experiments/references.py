"""The reference thesis' published values (tables 4.2, 5.1, 5.2 and 5.3) and what its figures 5.7 and 5.8
show, for the reports to print beside ours, always labelled as the reference's. Their LAD column is a GLAD model
trained on the perfect assistant's demonstrations, as is ours in the ``lad`` experiment.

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

# Table 4.2: validation RMSE (help samples) of reducer x model, the thesis' chapter-4 data (a real wheelchair, one
# driver, 360 scan readings). Our names: reducer -> model -> RMSE.
_T42_MODELS = ("linear", "lasso", "ridge", "gp-se", "gp-matern32", "gp-matern32-ard", "svr-linear", "svr-rbf",
               "svr-poly", "random-forest", "gradient-boosting")
_T42_ROWS = {
    "full": (0.4143, 0.3209, 0.6483, 0.4155, 0.4137, 0.4405, 0.3941, 0.4255, 0.4207, 0.3956, 0.3466),
    "subsample-256": (0.3893, 0.4840, 0.3353, 0.4541, 0.4445, 0.4390, 0.4125, 0.3931, 0.3444, 0.3595, 0.3277),
    "subsample-64": (0.3799, 0.3697, 0.3792, 0.3947, 0.3925, 0.3829, 0.3907, 0.5306, 0.4843, 0.3566, 0.3473),
    "subsample-16": (0.3659, 0.3647, 0.3651, 0.3788, 0.4162, 0.4593, 0.3662, 0.4297, 0.4227, 0.3430, 0.3587),
    "subsample-4": (0.3329, 0.3330, 0.3329, 0.3600, 0.3528, 0.3370, 0.3357, 0.4820, 0.3330, 0.3418, 0.3361),
    "none": (0.3214, 0.3214, 0.3214, 0.3085, 0.3058, 0.3048, 0.3291, 0.3337, 0.3824, 0.3794, 0.3321),
    "pca-99": (0.3831, 0.3983, 0.4536, 0.7630, 0.4771, 0.4587, 0.4115, 0.4391, 0.3598, 0.5585, 0.3506),
    "pca-90": (0.3639, 0.3590, 0.3793, 0.3922, 0.3890, 0.3912, 0.3951, 0.4486, 0.3507, 0.4013, 0.3460),
    "pca-75": (0.3659, 0.3660, 0.3659, 0.3511, 0.3554, 0.3589, 0.3825, 0.6660, 0.4661, 0.4531, 0.3823),
    "pca-50": (0.3513, 0.3516, 0.3514, 0.3556, 0.3975, 0.4029, 0.3429, 0.7010, 0.3332, 0.3546, 0.3373),
    "autoencoder-256": (0.3824, 0.5003, 0.3494, 0.3550, 0.3832, 0.3921, 0.4119, 0.3847, 0.4341, 0.3834, 0.3392),
    "autoencoder-64": (0.3396, 0.3288, 0.3375, 0.3389, 0.3282, 0.3358, 0.3366, 0.3202, 0.3335, 0.3282, 0.3332),
    "autoencoder-16": (0.3425, 0.3218, 0.3368, 0.2924, 0.2914, 0.2942, 0.3285, 0.3296, 0.3265, 0.3366, 0.3289),
    "autoencoder-4": (0.3410, 0.3214, 0.3214, 0.3172, 0.3081, 0.3276, 0.3342, 0.3218, 0.3124, 0.3442, 0.3313),
}
THESIS_TABLE_4_2 = {reducer: dict(zip(_T42_MODELS, row, strict=True)) for reducer, row in _T42_ROWS.items()}
THESIS_TABLE_4_2_BEST = ("autoencoder-16", "gp-matern32")  # the thesis' best cell (0.2914)
THESIS_TABLE_4_2_PRIOR = ("subsample-16", "gp-se")  # the combination of the latest earlier work it improves on

# Figures 5.7 and 5.8 publish curves, not numbers: what they show, in our words.
THESIS_FIG_5_7 = {
    "same course, same track": "keeps falling with the epochs: it cannot show the overfitting",
    "same course, other track": "keeps falling with the epochs: it cannot show the overfitting",
    "other course": "reaches its minimum early, then rises: the only set that shows the overfitting",
}
THESIS_FIG_5_8 = ("with equal amounts of training data, the set combined from several courses gives a lower test "
                  "loss on the unseen course than any set of repeated laps on one course")

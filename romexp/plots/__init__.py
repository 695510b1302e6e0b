"""Paper figures: pure plotting functions (arrays in, PNG out). See ``romexp.plots.figures``."""

from romexp.plots.figures import (
    horizontal_msv,
    plot_energy_spectrum,
    plot_field_rmse,
    plot_field_slices,
    plot_forecast_skill,
    plot_performance,
    plot_sweep,
    plot_trajectory_3d,
    wind_direction_deg,
    wind_profile_along,
)
from romexp.plots.run import FIGURE_FILES, figures_for_run

__all__ = [
    "FIGURE_FILES",
    "figures_for_run",
    "horizontal_msv",
    "plot_energy_spectrum",
    "plot_field_rmse",
    "plot_field_slices",
    "plot_forecast_skill",
    "plot_performance",
    "plot_sweep",
    "plot_trajectory_3d",
    "wind_direction_deg",
    "wind_profile_along",
]

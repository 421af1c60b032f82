"""A current source over in-memory Datasets (analytic worlds, tests, demos).

The synthetic ocean (`strandrisk.ocean.synthetic.SyntheticOcean`) and real archives
(`strandrisk.fields.currents.FileCurrentSource`) offer ``hindcast(start, end, region)`` and
``forecast(issued, region)``; `DatasetSource` offers the same over a truth Dataset and
an optional forecast Dataset (e.g. an analytic field with a perturbation), so every
controller and notebook runs on any of them.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .grid import as_region
from .schema import LAT, LON, TIME, bracket, check_currents, held

_FIVE_DAYS = np.timedelta64(5, "D")
_ONE_DAY = np.timedelta64(1, "D")


class DatasetSource:
    """Truth and forecasts cut from canonical currents Datasets.

    Parameters
    ----------
    truth : xr.Dataset
        The canonical currents the vessel moves in.
    forecast : xr.Dataset, optional
        What forecasts are cut from (default: the truth, a perfect forecast).
    horizon : np.timedelta64
        Forecast length (the paper's HYCOM forecasts: 5 days).
    issue_every : np.timedelta64
        Forecasts are issued at multiples of this after the truth's first time.
    """

    def __init__(self, truth: xr.Dataset, forecast: xr.Dataset | None = None, *,
                 horizon=_FIVE_DAYS, issue_every=_ONE_DAY):
        check_currents(truth, "truth")
        if forecast is not None:
            check_currents(forecast, "forecast")
        self.truth = truth
        self.forecast_field = truth if forecast is None else forecast
        self.horizon = np.timedelta64(horizon, "s")
        self.issue_every = np.timedelta64(issue_every, "s")
        self.region = (float(truth[LON].min()), float(truth[LON].max()),
                       float(truth[LAT].min()), float(truth[LAT].max()))

    def _cut(self, ds: xr.Dataset, start, end, region, what: str) -> xr.Dataset:
        r = as_region(region) if region is not None else as_region(self.region)
        t = ds[TIME].values
        start, end = np.datetime64(start, "ns"), np.datetime64(end, "ns")
        if start < t[0] or end > t[-1]:
            raise ValueError(f"{what}: asked {start}..{end}, the data cover {t[0]}..{t[-1]}")
        # Keep the bracketing time levels so interpolation over [start, end] works.
        lon, lat = ds[LON].values, ds[LAT].values
        eps = 1e-6
        if (r.lon_min < lon[0] - eps or r.lon_max > lon[-1] + eps
                or r.lat_min < lat[0] - eps or r.lat_max > lat[-1] + eps):
            raise ValueError(f"{what}: box {tuple(r)} is outside the data "
                             f"({lon[0]}..{lon[-1]}, {lat[0]}..{lat[-1]})")
        # And the bracketing cells, so that the box is inside the cut's extent.
        return ds.isel({TIME: bracket(t, start, end),
                        LON: bracket(lon, r.lon_min + eps, r.lon_max - eps),
                        LAT: bracket(lat, r.lat_min + eps, r.lat_max - eps)})

    def hindcast(self, start, end, region=None) -> xr.Dataset:
        """The truth over [start, end] and ``region``."""
        return self._cut(self.truth, start, end, region, "hindcast")

    @property
    def issue_times(self) -> np.ndarray:
        """Times at which forecasts are issued."""
        t = self.forecast_field[TIME].values
        first = np.datetime64(t[0], "s")
        n = int((np.datetime64(t[-1], "s") - first) // self.issue_every)
        return first + np.arange(n + 1) * self.issue_every

    def latest_issue(self, t) -> np.datetime64:
        """The newest issue time at or before ``t``."""
        valid = self.issue_times
        k = int(np.searchsorted(valid, np.datetime64(t, "s"), side="right")) - 1
        if k < 0:
            raise ValueError(f"forecast: no forecast issued at or before {t} "
                             f"(first: {valid[0]})")
        return valid[k]

    @property
    def start(self) -> np.datetime64:
        """First time of the truth."""
        return np.datetime64(self.truth[TIME].values[0], "s")

    @property
    def end(self) -> np.datetime64:
        """Last time of the truth."""
        return np.datetime64(self.truth[TIME].values[-1], "s")

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The forecast issued at ``issued`` (an issue time), for its horizon."""
        issued = np.datetime64(issued, "s")
        valid = self.issue_times
        if issued not in valid:
            raise ValueError(f"forecast: {issued} is not an issue time; issued every "
                             f"{self.issue_every} from {valid[0]} to {valid[-1]}")
        t_last = np.datetime64(self.forecast_field[TIME].values[-1], "s")
        end = min(issued + self.horizon, t_last)
        return self._cut(self.forecast_field, issued, end, region, "forecast")


#: What every product made on the real Mediterranean currents says about them.
REAL_MED_LABEL = ("REAL currents (CMEMS DUACS 2005, geostrophic; no Ekman drift, "
                  "no tides)")


class PersistenceSource(DatasetSource):
    """Real analyses as the truth, persistence as the forecast.

    No archive of real forecasts is reachable offline, so the forecast is the honest
    baseline forecasters use: the analysis of the issue day held unchanged over the
    horizon (5 days), issued daily. The truth is the analysis archive itself, e.g. the
    daily DUACS geostrophic currents from `strandrisk.fields.currents.geostrophic_currents`.

    Parameters
    ----------
    truth : xr.Dataset
        Canonical currents (daily analyses).
    horizon, issue_every : np.timedelta64
        Forecast length (5 days) and issue spacing (1 day, at the truth's times).
    label : str
        What the currents are, for figures and tables.
    """

    def __init__(self, truth: xr.Dataset, *, horizon=_FIVE_DAYS, issue_every=_ONE_DAY,
                 label: str = "REAL currents"):
        super().__init__(truth, horizon=horizon, issue_every=issue_every)
        self.label = label

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The analysis at ``issued`` (an issue time) held for the full horizon.

        Time levels every ``issue_every`` from ``issued`` to ``issued + horizon``, all
        equal to the analysis of the issue time (so also past the archive's end:
        persistence needs no future data).
        """
        issued = np.datetime64(issued, "s")
        valid = self.issue_times
        if issued not in valid:
            raise ValueError(f"forecast: {issued} is not an issue time; issued every "
                             f"{self.issue_every} from {valid[0]} to {valid[-1]}")
        out = held(self._cut(self.truth, issued, issued, region, "forecast"), issued,
                   self.horizon, self.issue_every)
        out.attrs = {**self.truth.attrs, "forecast_issued": str(issued),
                     "forecast_kind": "persistence: the analysis of the issue time held "
                                      f"for {self.horizon.astype('timedelta64[h]')}",
                     "currents_label": self.label}
        return out


class SourceWrapper:
    """A current source seen through a change of its forecasts (or truth).

    Everything the wrapper does not define is the wrapped ``source``'s own (issue
    times, period, region, land mask), so a wrapper goes wherever a source goes:
    missions, the benchmark, the skill tables, a Dask worker.
    """

    def __init__(self, source):
        self.source = source

    def __getattr__(self, name):  # everything else is the source's own
        # (not "source" itself, nor dunders: unpickling on a Dask worker asks before
        # __dict__ is filled, and the lookup would recurse)
        if name == "source" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.source, name)

    def hindcast(self, start, end, region=None, **kwargs) -> xr.Dataset:
        """The source's truth."""
        return self.source.hindcast(start, end, region, **kwargs)


class PerfectForecast(SourceWrapper):
    """Any current source with its truth as the forecast: the paper's "known currents".

    The paper's guarantee (Sec. III) is for a policy flown on the currents it planned on;
    wrapping the benchmark's source in this isolates the solver and controller from
    forecast error: the forecast issued at ``issued`` is the source's own hindcast over
    the same horizon and box (issue times, period and truth unchanged).

    Parameters
    ----------
    source
        A current source (`strandrisk.ocean.synthetic.SyntheticOcean`, `DatasetSource`,
        `strandrisk.fields.currents.FileCurrentSource`, ...).
    horizon : np.timedelta64, optional
        Forecast length (default: the source's ``horizon`` or ``settings.horizon_h``,
        else 5 days).
    """

    def __init__(self, source, horizon=None):
        super().__init__(source)
        if horizon is None:
            horizon = getattr(source, "horizon", None)
        if horizon is None and hasattr(getattr(source, "settings", None), "horizon_h"):
            horizon = np.timedelta64(int(source.settings.horizon_h), "h")
        self.horizon = np.timedelta64(_FIVE_DAYS if horizon is None else horizon, "s")
        self.label = f"{getattr(source, 'label', type(source).__name__)}, perfect forecasts"

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The truth from ``issued`` over the horizon (cut at the source's end)."""
        issued = np.datetime64(issued, "s")
        end = issued + self.horizon
        last = getattr(self.source, "end", None)
        if last is not None:
            end = min(end, np.datetime64(last, "s"))
        return self.source.hindcast(issued, end, region)

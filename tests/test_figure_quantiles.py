"""The convergence bands' quantiles: all rows at once, as pandas and NumPy give them one by one."""

import numpy as np
import pandas as pd
import pytest

from workbench.reports.figures import row_quantiles


@pytest.mark.parametrize("columns", [1, 2, 3, 10])
def test_row_quantiles_equal_pandas_to_the_last_bit_with_nan_and_empty_rows(columns):
    rng = np.random.default_rng(columns)
    values = rng.lognormal(size=(400, columns))
    values[rng.random(values.shape) < 0.3] = np.nan
    values[:5] = np.nan  # rows with no value: NaN quantiles
    values[5:10] = 1.5  # ties
    got = row_quantiles(values, (0.25, 0.5, 0.75))
    expected = np.array([pd.DataFrame(values).quantile(q, axis=1).to_numpy() for q in (0.25, 0.5, 0.75)])
    np.testing.assert_array_equal(got, expected)
    assert np.isnan(got[:, :5]).all() and (got[:, 5:10] == 1.5).all()

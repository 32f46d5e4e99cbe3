import pytest

from casnav.params_check import require


def test_require_names_the_owner_and_the_first_failed_check():
    require("P", [(True, "fine")])
    with pytest.raises(ValueError, match=r"^P: b must be > 0$"):
        require("P", [(True, "a"), (False, "b must be > 0"), (False, "c")])

"""The host registry: what it accepts and how it finds a policy's host."""

import pytest

from force_adapter import find_host, register_host, registered_hosts
from force_adapter.testing import ToyHost, ToyPolicy


def test_a_registered_host_is_found_for_its_policies():
    register_host(ToyHost())
    assert isinstance(find_host(ToyPolicy()), ToyHost) and "toy" in registered_hosts()


def test_an_object_that_is_not_a_host_is_refused_listing_the_protocol():
    class Half:
        name = "half"

        def supports(self, policy):
            return True

    with pytest.raises(
        TypeError, match=r"does not implement PolicyHost \(name, supports, spec, supported_fusions, is_wrapped, attach"
    ):
        register_host(Half())
    assert "half" not in registered_hosts()

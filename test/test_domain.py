# Copyright 2026 The dftc_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""dftc_ros.sim.domain: a domain with a live participant is seen as taken."""

import os

from dftc_ros.sim.domain import domain_in_use, free_domain_id
import pytest

pytestmark = pytest.mark.ros


def test_the_sessions_domain_is_in_use_while_a_node_lives_on_it(probe):
    ours = int(os.environ['ROS_DOMAIN_ID'])  # conftest's pick; the probe node lives on it
    assert domain_in_use(ours)
    if not domain_in_use(ours + 1):  # the other candidate: never ours while it is taken
        assert all(free_domain_id(ours, ours + 2) == ours + 1 for _ in range(5))


def test_a_domain_without_participants_is_free():
    free = free_domain_id(100, 102)  # above the range any session here draws from
    assert free in (100, 101) and not domain_in_use(free)

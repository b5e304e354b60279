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

"""Exceptions raised by the core when an input breaks a rule of the method."""


class DftcError(ValueError):
    """Base of every error the core raises for a bad value; a ``ValueError``."""


class InvalidParameterError(DftcError):
    """A gain, model constant or setting is outside its documented range."""


class InvalidStateError(DftcError):
    """A state or reference holds a non-finite or absurd value."""


class PreviewError(DftcError):
    """A reference preview is too short or not on the Δt grid."""

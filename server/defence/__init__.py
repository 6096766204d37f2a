"""The user strikes back: incoming strikes seen from the tracked limbs, touches on the
fighter's body, the fighter's reactions. Pure numeric code: arrays in, arrays out."""

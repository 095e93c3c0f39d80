"""The analysis of one static state: regions made consistent with the state before, split and joined, and the object tracker that labels the actions."""

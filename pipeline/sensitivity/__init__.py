"""Global sensitivity analysis with SALib (`analysis`) and the UM-Bridge model server (`serve`)."""

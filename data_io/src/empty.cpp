// Placeholder translation unit for a data_io area that has no sources yet.

"""CORHDA servo bridge: CiA 402 drives behind a TwinCAT PLC over ADS, replacing hw_sim in the graph."""

# module polygonize

lapnav_add_gtest(NAME LapNavPicturesTests SOURCES OffScreenPictureTest.cxx
  LIBRARIES LapNavPictures VTK::FiltersSources VTK::IOImage VTK::ImagingCore LABELS gui)

/// OpenNI2 frame source: a live Kinect v1 / Xtion / PrimeSense device, or an .oni recording.
///
/// Spec (after "openni2:"):   [TARGET][?key=value&key=value...]
///   TARGET  ""            the first device OpenNI2 finds
///           FILE.oni      a recording (any existing regular file is taken as one)
///           URI           a device URI as OpenNI2 lists it (PS1080: "1d27/0601@1/5",
///                         libfreenect: "freenect://0")
///   keys    depth=WxH@FPS       depth mode (default 640x480@30)
///           depth_format=1mm|100um|auto  depth unit (default auto: 1 mm if offered, else 100 um)
///           color=WxH@FPS       colour mode, RGB888 (default 640x480@30)
///           registration=on|off depth registered to colour (default on, when supported)
///           sync=on|off         depth/colour frame sync (default on, when supported)
///           speed=S             .oni playback speed: 1 = recorded rate, 2 = twice as fast,
///                               0 or -1 = as fast as the reader takes frames, none dropped
///                               (default SourceOptions::playback_speed)
///           timeout_ms=N        a live device that delivers nothing for N ms has failed
///                               (default 2000; the first frame may take 5000)
///           reconnect=on|off    on a failure, wait for the device to come back (default
///                               SourceOptions::reconnect)
///           reconnect_timeout_s=S  give up reconnecting after S seconds (default 0 = never)
///           max_pair_gap_ms=T   depth and colour further apart than T are not paired
///                               (default half a frame period)
///
/// Frames: colour RGB888 converted to BGR CV_8UC3, depth CV_16UC1 in the device's unit
/// (DEPTH_1_MM: depth_scale 1000; DEPTH_100_UM: depth_scale 10000), paired by timestamp; utime
/// is the colour frame's device timestamp in microseconds (a recording starts at 0; after a
/// reconnect utime keeps increasing). Intrinsics come from SourceOptions (camera_file, then
/// camera_preset) or else from the colour stream's field of view; depth_scale always follows
/// the depth pixel format.
#pragma once

#include "rgbdvo/drivers/frame_source.hpp"

#include <functional>
#include <string>
#include <vector>

namespace rgbdvo {

/// Opens an OpenNI2 device or recording (see above). Throws SourceError with one line: no
/// device (listing the drivers found and what to check), a device mode it lacks (listing the
/// modes it has), an unreadable or empty recording.
std::unique_ptr<FrameSource> makeOpenni2Source(const std::string& arg, const SourceOptions& opt);

/// What the first `n` bytes of an .oni file say (magic, version, maxTimestamp), one line, for
/// the error when OpenNI2 refuses a file: "it is not an .oni recording (magic '...')", "the
/// recording is empty ...", "header version 1.0.0.0, maxTimestamp N us". Reads at most 20 bytes.
std::string describeOniHeaderBytes(const unsigned char* header, size_t n);

/// Folder(s) the loaded libOpenNI2 takes drivers from (OpenNI2/Drivers beside the library, or
/// the Repository= of its OpenNI.ini).
std::vector<std::string> openni2DriverFolders();

/// Driver files in those folders ("PS1080 (libPS1080.so.0)", ...), for messages.
std::vector<std::string> openni2DriversFound();

/// Path of the libOpenNI2 this process loaded ("" when unknown).
std::string openni2LibraryPath();

/// Records `frames` depth+colour frame pairs from `device_spec` ("openni2:" or
/// "openni2:URI?..."; modes and registration as for the source) into `oni_path` with
/// openni::Recorder (depth lossless 16z, colour uncompressed unless `lossy_color`: JPEG).
/// The recorder is started before the streams, so the file holds every frame from the first
/// (a few more than `frames` may follow). `on_frame` sees each pair as read live. Throws
/// SourceError (on a failure mid-way the file still holds what was recorded). Returns the
/// number of pairs read.
int recordOni(const std::string& device_spec, const std::string& oni_path, int frames, bool lossy_color = false,
              const std::function<void(const Frame&)>& on_frame = {});

}  // namespace rgbdvo

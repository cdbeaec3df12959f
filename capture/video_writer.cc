#include "capture/video_writer.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
}
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/atomic_file.h"

namespace mvcap {
namespace {

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, text, sizeof(text));
  return text;
}

bool IsGray(const std::string& pixel_format) {
  return pixel_format == "mono8" || pixel_format.rfind("bayer_", 0) == 0;
}

}  // namespace

const char* VideoCodecName(VideoCodec codec) {
  switch (codec) {
    case VideoCodec::kFfv1:
      return "ffv1";
    case VideoCodec::kMjpeg:
      return "mjpeg";
    case VideoCodec::kRaw:
      return "raw";
    case VideoCodec::kFfvhuff:
      return "ffvhuff";
  }
  return "?";
}

std::optional<VideoCodec> ParseVideoCodec(const std::string& name) {
  if (name == "ffv1") return VideoCodec::kFfv1;
  if (name == "mjpeg") return VideoCodec::kMjpeg;
  if (name == "raw") return VideoCodec::kRaw;
  if (name == "ffvhuff") return VideoCodec::kFfvhuff;
  return std::nullopt;
}

void VideoWriterOptions::Check() const {
  if (mjpeg_quality < 1 || mjpeg_quality > 100)
    throw std::invalid_argument("VideoWriterOptions: mjpeg_quality must be in 1..100");
  if (!(fps > 0)) throw std::invalid_argument("VideoWriterOptions: fps must be > 0");
}

struct VideoWriter::Impl {
  std::string path;
  VideoWriterOptions options;
  int width = 0, height = 0;
  bool gray = true;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  int64_t first_timestamp_ns = 0;
  int64_t last_pts = -1;
  int64_t frames = 0;
  bool header_written = false;
  bool closed = false;

  ~Impl() {
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }

  // Sends `in` (nullptr = flush) and writes every packet that comes out.
  bool Encode(AVFrame* in, std::string* error) {
    int ret = avcodec_send_frame(codec, in);
    if (ret < 0) {
      if (error) *error = path + ": encoder: " + AvError(ret);
      return false;
    }
    while (true) {
      ret = avcodec_receive_packet(codec, packet);
      if (ret == AVERROR(EAGAIN) || ret == AVERROR_EOF) return true;
      if (ret < 0) {
        if (error) *error = path + ": encoder: " + AvError(ret);
        return false;
      }
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      ret = av_write_frame(format, packet);
      av_packet_unref(packet);
      if (ret < 0) {
        if (error) *error = path + ": write: " + AvError(ret);
        return false;
      }
      if (options.flush_every_frame) {
        av_write_frame(format, nullptr);  // Matroska: ends the cluster, writes it to the file
        avio_flush(format->pb);
        if (format->pb->error < 0) {
          if (error) *error = path + ": write: " + AvError(format->pb->error);
          return false;
        }
      }
      ++frames;
    }
  }
};

VideoWriter::VideoWriter() : impl_(std::make_unique<Impl>()) {}
VideoWriter::~VideoWriter() {
  if (impl_ && !impl_->closed) Close(nullptr);
}

std::unique_ptr<VideoWriter> VideoWriter::Open(const std::string& path, int width, int height,
                                               const std::string& pixel_format,
                                               const VideoWriterOptions& options,
                                               std::string* error) {
  options.Check();
  if (width <= 0 || height <= 0) throw std::invalid_argument("VideoWriter: empty image size");
  if (!IsGray(pixel_format) && pixel_format != "bgr8")
    throw std::invalid_argument("VideoWriter: unsupported pixel format " + pixel_format);
  std::unique_ptr<VideoWriter> writer(new VideoWriter());
  Impl& d = *writer->impl_;
  d.path = path;
  d.options = options;
  d.width = width;
  d.height = height;
  d.gray = IsGray(pixel_format);
  auto fail = [&](const std::string& what, int code) -> std::unique_ptr<VideoWriter> {
    if (error) *error = path + ": " + what + (code < 0 ? ": " + AvError(code) : "");
    d.closed = true;
    return nullptr;
  };
  int ret = avformat_alloc_output_context2(&d.format, nullptr, "matroska", path.c_str());
  if (ret < 0 || !d.format) return fail("cannot create Matroska muxer", ret);
  if (options.bit_exact) d.format->flags |= AVFMT_FLAG_BITEXACT;

  AVCodecID codec_id = AV_CODEC_ID_FFV1;
  AVPixelFormat pix_fmt = d.gray ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_BGR0;
  if (options.codec == VideoCodec::kMjpeg) {
    codec_id = AV_CODEC_ID_MJPEG;
    pix_fmt = AV_PIX_FMT_YUVJ420P;
  } else if (options.codec == VideoCodec::kRaw) {
    codec_id = AV_CODEC_ID_RAWVIDEO;
    pix_fmt = d.gray ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_BGR24;
  } else if (options.codec == VideoCodec::kFfvhuff) {
    codec_id = AV_CODEC_ID_FFVHUFF;
    pix_fmt = d.gray ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_GBRP;
  }
  const AVCodec* encoder = avcodec_find_encoder(codec_id);
  if (!encoder) return fail(std::string("no encoder ") + VideoCodecName(options.codec), 0);
  d.stream = avformat_new_stream(d.format, nullptr);
  d.codec = avcodec_alloc_context3(encoder);
  if (!d.stream || !d.codec) return fail("out of memory", 0);
  d.codec->width = width;
  d.codec->height = height;
  d.codec->pix_fmt = pix_fmt;
  d.codec->time_base = AVRational{1, 1000};  // ms, as Matroska stores
  const int fps_milli = static_cast<int>(std::lround(options.fps * 1000));
  d.codec->framerate = AVRational{fps_milli, 1000};
  d.codec->gop_size = 1;  // intra only: every frame decodes on its own
  d.codec->thread_count = 1;
  if (options.bit_exact) d.codec->flags |= AV_CODEC_FLAG_BITEXACT;
  if (options.codec == VideoCodec::kFfv1) {
    av_opt_set_int(d.codec->priv_data, "slicecrc", 1, 0);  // per-slice CRC: damage is detected
    d.codec->level = 3;
  }
  if (options.codec == VideoCodec::kFfvhuff) {
    // Per-frame Huffman tables adapted to the frames so far (each frame still carries its own
    // tables and decodes alone) and the median predictor on planar G, B, R: the cheapest
    // lossless setting measured (bench/console_bench_recording), 0.7x the size of fixed tables.
    av_opt_set_int(d.codec->priv_data, "context", 1, 0);
    av_opt_set(d.codec->priv_data, "pred", "median", 0);
  }
  if (options.codec == VideoCodec::kMjpeg) {
    const int q = 1 + (100 - options.mjpeg_quality) * 30 / 99;  // 100 -> 1, 1 -> 31
    d.codec->flags |= AV_CODEC_FLAG_QSCALE;
    d.codec->global_quality = FF_QP2LAMBDA * q;
    d.codec->qmin = d.codec->qmax = q;
    d.codec->color_range = AVCOL_RANGE_JPEG;
  }
  if (d.format->oformat->flags & AVFMT_GLOBALHEADER) d.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  ret = avcodec_open2(d.codec, encoder, nullptr);
  if (ret < 0)
    return fail(std::string("cannot open encoder ") + VideoCodecName(options.codec), ret);
  ret = avcodec_parameters_from_context(d.stream->codecpar, d.codec);
  if (ret < 0) return fail("codec parameters", ret);
  d.stream->time_base = d.codec->time_base;
  d.stream->avg_frame_rate = d.codec->framerate;
  ret = avio_open(&d.format->pb, path.c_str(), AVIO_FLAG_WRITE);
  if (ret < 0) return fail("cannot create file", ret);
  AVDictionary* muxer_options = nullptr;
  // Small clusters; the Cues (index) at the end are optional for reading.
  av_dict_set(&muxer_options, "cluster_time_limit", "0", 0);
  // Uncompressed BGR has no native Matroska codec id: store it the VFW way (FFmpeg reads it).
  if (options.codec == VideoCodec::kRaw) av_dict_set(&muxer_options, "allow_raw_vfw", "1", 0);
  ret = avformat_write_header(d.format, &muxer_options);
  av_dict_free(&muxer_options);
  if (ret < 0) return fail("cannot write header", ret);
  avio_flush(d.format->pb);
  d.header_written = true;
  d.frame = av_frame_alloc();
  d.packet = av_packet_alloc();
  d.frame->format = pix_fmt;
  d.frame->width = width;
  d.frame->height = height;
  ret = av_frame_get_buffer(d.frame, 0);
  if (ret < 0) return fail("frame buffer", ret);
  return writer;
}

bool VideoWriter::Write(const cv::Mat& image, int64_t timestamp_ns, std::string* error) {
  Impl& d = *impl_;
  if (d.closed) {
    if (error) *error = d.path + ": write after close";
    return false;
  }
  const int type = d.gray ? CV_8UC1 : CV_8UC3;
  if (image.rows != d.height || image.cols != d.width || image.type() != type)
    throw std::invalid_argument("VideoWriter::Write: expected " + std::to_string(d.width) + "x" +
                                std::to_string(d.height) + (d.gray ? " CV_8UC1" : " CV_8UC3") +
                                " image for " + d.path);
  int ret = av_frame_make_writable(d.frame);
  if (ret < 0) {
    if (error) *error = d.path + ": frame buffer: " + AvError(ret);
    return false;
  }
  AVFrame* f = d.frame;
  auto copy_plane = [](const cv::Mat& src, uint8_t* dst, int dst_stride) {
    for (int r = 0; r < src.rows; ++r)
      std::memcpy(dst + size_t(r) * dst_stride, src.ptr(r), src.cols * src.elemSize());
  };
  if (d.options.codec == VideoCodec::kMjpeg) {
    cv::Mat gray_or_yuv;
    if (d.gray) {
      copy_plane(image, f->data[0], f->linesize[0]);
      for (int p = 1; p <= 2; ++p)
        for (int r = 0; r < (d.height + 1) / 2; ++r)
          std::memset(f->data[p] + size_t(r) * f->linesize[p], 128, (d.width + 1) / 2);
    } else {
      // OpenCV's I420 needs even sizes; JPEG full-range YCbCr (BT.601) as libjpeg.
      cv::Mat yuv;
      cv::cvtColor(image, yuv, cv::COLOR_BGR2YUV_I420);
      const int cw = d.width / 2, ch = d.height / 2;
      cv::Mat y = yuv.rowRange(0, d.height);
      copy_plane(y, f->data[0], f->linesize[0]);
      const uint8_t* u = yuv.ptr(d.height);
      const uint8_t* v = u + size_t(cw) * ch;
      for (int r = 0; r < ch; ++r) {
        std::memcpy(f->data[1] + size_t(r) * f->linesize[1], u + size_t(r) * cw, cw);
        std::memcpy(f->data[2] + size_t(r) * f->linesize[2], v + size_t(r) * cw, cw);
      }
    }
  } else if (d.gray || d.options.codec == VideoCodec::kRaw) {
    copy_plane(image, f->data[0], f->linesize[0]);
  } else if (d.options.codec == VideoCodec::kFfvhuff) {
    // Interleaved B, G, R -> the encoder's planes G (0), B (1), R (2), in one pass.
    cv::Mat planes[3];
    for (int p = 0; p < 3; ++p)
      planes[p] =
          cv::Mat(d.height, d.width, CV_8UC1, f->data[p], static_cast<size_t>(f->linesize[p]));
    const int from_to[] = {0, 1, 1, 0, 2, 2};
    cv::mixChannels(&image, 1, planes, 3, from_to, 3);
  } else {
    // BGR -> BGRA straight into the encoder's frame (one pass, no intermediate image).
    cv::Mat bgra(d.height, d.width, CV_8UC4, f->data[0], static_cast<size_t>(f->linesize[0]));
    cv::cvtColor(image, bgra, cv::COLOR_BGR2BGRA);
  }
  if (d.frames == 0 && d.last_pts < 0) d.first_timestamp_ns = timestamp_ns;
  int64_t pts = (timestamp_ns - d.first_timestamp_ns) / 1000000;
  if (pts <= d.last_pts) pts = d.last_pts + 1;
  d.last_pts = pts;
  f->pts = pts;
  return d.Encode(f, error);
}

bool VideoWriter::Close(std::string* error) {
  Impl& d = *impl_;
  if (d.closed) return true;
  d.closed = true;
  bool ok = true;
  if (d.header_written) {
    ok = d.Encode(nullptr, error);
    const int ret = av_write_trailer(d.format);
    if (ret < 0 && ok) {
      if (error) *error = d.path + ": trailer: " + AvError(ret);
      ok = false;
    }
  }
  if (d.format && d.format->pb) {
    avio_closep(&d.format->pb);
  }
  return ok;
}

int64_t VideoWriter::frames() const { return impl_->frames; }
const std::string& VideoWriter::path() const { return impl_->path; }

int64_t CountVideoPackets(const std::string& path, std::string* error) {
  AVFormatContext* format = nullptr;
  int ret = avformat_open_input(&format, path.c_str(), nullptr, nullptr);
  if (ret < 0) {
    if (error) *error = path + ": cannot open: " + AvError(ret);
    return -1;
  }
  AVPacket* packet = av_packet_alloc();
  int64_t count = 0;
  while (av_read_frame(format, packet) >= 0) {
    if (!(packet->flags & AV_PKT_FLAG_CORRUPT)) ++count;
    av_packet_unref(packet);
  }
  av_packet_free(&packet);
  avformat_close_input(&format);
  return count;
}

bool TruncateVideo(const std::string& path, int64_t frames, std::string* error) {
  AVFormatContext* in = nullptr;
  int ret = avformat_open_input(&in, path.c_str(), nullptr, nullptr);
  if (ret < 0) {
    if (error) *error = path + ": cannot open: " + AvError(ret);
    return false;
  }
  avformat_find_stream_info(in, nullptr);
  const std::string tmp = TemporaryPathFor(path) + ".mkv";
  AVFormatContext* out = nullptr;
  bool ok = false;
  std::string what;
  do {
    if (in->nb_streams != 1) {
      what = "expected one video stream";
      break;
    }
    ret = avformat_alloc_output_context2(&out, nullptr, "matroska", tmp.c_str());
    if (ret < 0) {
      what = "muxer";
      break;
    }
    AVStream* os = avformat_new_stream(out, nullptr);
    avcodec_parameters_copy(os->codecpar, in->streams[0]->codecpar);
    os->time_base = in->streams[0]->time_base;
    ret = avio_open(&out->pb, tmp.c_str(), AVIO_FLAG_WRITE);
    if (ret < 0) {
      what = "create " + tmp;
      break;
    }
    AVDictionary* muxer_options = nullptr;
    av_dict_set(&muxer_options, "allow_raw_vfw", "1", 0);
    ret = avformat_write_header(out, &muxer_options);
    av_dict_free(&muxer_options);
    if (ret < 0) {
      what = "header";
      break;
    }
    AVPacket* packet = av_packet_alloc();
    int64_t n = 0;
    while (n < frames && (ret = av_read_frame(in, packet)) >= 0) {
      av_packet_rescale_ts(packet, in->streams[0]->time_base, os->time_base);
      packet->stream_index = 0;
      packet->pos = -1;
      ret = av_write_frame(out, packet);
      av_packet_unref(packet);
      if (ret < 0) break;
      ++n;
    }
    av_packet_free(&packet);
    if (n < frames) {
      what = "only " + std::to_string(n) + " frames readable";
      break;
    }
    ret = av_write_trailer(out);
    if (ret < 0) {
      what = "trailer";
      break;
    }
    ok = true;
  } while (false);
  if (out) {
    if (out->pb) avio_closep(&out->pb);
    avformat_free_context(out);
  }
  avformat_close_input(&in);
  if (ok && std::rename(tmp.c_str(), path.c_str()) != 0) {
    what = "rename " + tmp;
    ok = false;
  }
  if (!ok) {
    std::remove(tmp.c_str());
    if (error) *error = path + ": truncate: " + what + (ret < 0 ? ": " + AvError(ret) : "");
  }
  return ok;
}

}  // namespace mvcap
